// Map loading (.ply / .pcd ASCII and binary, .bt) and the travexplorer-plan
// CLI on files written here: exit 0 with a path over the stair, 1 without a
// path, 2 for bad files and points off every support surface.
#include "travexplorer/planning/map_loader.hpp"

#include <gtest/gtest.h>

#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "travexplorer/map/octomap_io.hpp"
#include "travexplorer/sim/box_world.hpp"

namespace travexplorer {
namespace {

namespace fs = std::filesystem;

fs::path work_dir() {
  const fs::path d = fs::temp_directory_path() / ("travexplorer_map_loader_" + std::to_string(::getpid()));
  fs::create_directories(d);
  return d;
}

/// Voxel centres of a box world: the points of a synthetic scan.
std::vector<Vec3> world_points(const sim::BoxWorld& w) {
  const GridGeometry g(0.05);
  std::vector<Vec3> out;
  for (const VoxelIndex& v : w.rasterize(g)) out.push_back(g.center_of(v));
  return out;
}

void write_ply(const fs::path& p, const std::vector<Vec3>& pts, bool binary, bool as_double) {
  std::ofstream out(p, std::ios::binary);
  const char* t = as_double ? "double" : "float";
  out << "ply\nformat " << (binary ? "binary_little_endian" : "ascii") << " 1.0\ncomment test\n"
      << "element vertex " << pts.size() << "\nproperty " << t << " x\nproperty " << t << " y\nproperty " << t
      << " z\nproperty uchar red\nelement face 0\nproperty list uchar int vertex_indices\nend_header\n";
  for (const Vec3& q : pts) {
    if (binary) {
      for (int a = 0; a < 3; ++a) {
        if (as_double) {
          const double d = q[a];
          out.write(reinterpret_cast<const char*>(&d), 8);
        } else {
          const float f = float(q[a]);
          out.write(reinterpret_cast<const char*>(&f), 4);
        }
      }
      out.put(char(7));
    } else {
      out << q.x() << ' ' << q.y() << ' ' << q.z() << " 7\n";
    }
  }
}

void write_pcd(const fs::path& p, const std::vector<Vec3>& pts, bool binary) {
  std::ofstream out(p, std::ios::binary);
  out << "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z intensity\nSIZE 4 4 4 4\nTYPE F F F F\nCOUNT 1 1 1 1\nWIDTH "
      << pts.size() << "\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS " << pts.size() << "\nDATA "
      << (binary ? "binary" : "ascii") << "\n";
  for (const Vec3& q : pts) {
    const float f[4] = {float(q.x()), float(q.y()), float(q.z()), 1.0f};
    if (binary)
      out.write(reinterpret_cast<const char*>(f), 16);
    else
      out << f[0] << ' ' << f[1] << ' ' << f[2] << " 1\n";
  }
}

void write_text(const fs::path& p, const std::string& s) { std::ofstream(p, std::ios::binary) << s; }

/// The voxels a loaded map marks occupied, sorted.
std::vector<VoxelIndex> occupied(const VoxelMap& m) {
  std::vector<VoxelIndex> v;
  m.for_each_occupied([&](const VoxelIndex& x) { v.push_back(x); });
  std::sort(v.begin(), v.end());
  return v;
}

TEST(MapLoader, PlyAndPcdInEveryEncodingGiveTheRasterisedWorld) {
  const sim::BoxWorld w = sim::straight_stair(4);
  const std::vector<Vec3> pts = world_points(w);
  const std::vector<VoxelIndex> expected = w.rasterize(GridGeometry(0.05));
  const fs::path d = work_dir();
  struct Case {
    std::string name;
    bool binary, as_double, ply;
  };
  for (const Case& c :
       {Case{"a.ply", false, false, true}, Case{"b.ply", true, false, true}, Case{"c.ply", true, true, true},
        Case{"d.pcd", false, false, false}, Case{"e.pcd", true, false, false}}) {
    SCOPED_TRACE(c.name);
    if (c.ply)
      write_ply(d / c.name, pts, c.binary, c.as_double);
    else
      write_pcd(d / c.name, pts, c.binary);
    EXPECT_EQ(load_point_cloud(d / c.name).size(), pts.size());
    EXPECT_EQ(occupied(load_map(d / c.name)), expected);
  }
}

TEST(MapLoader, BadFilesNameTheFileAndWhatWasExpected) {
  const fs::path d = work_dir();
  auto expect_error = [](const fs::path& p, const std::string& needle) {
    try {
      (void)load_map(p);
      ADD_FAILURE() << p << ": no error";
    } catch (const InputError& e) {
      const std::string what = e.what();
      EXPECT_NE(what.find(p.string()), std::string::npos) << what;
      EXPECT_NE(what.find(needle), std::string::npos) << what;
    }
  };
  expect_error(d / "missing.ply", "cannot open");
  write_text(d / "x.txt", "hello");
  expect_error(d / "x.txt", "expected a map file");
  write_text(d / "bad_magic.ply", "plx\n");
  expect_error(d / "bad_magic.ply", "ply");
  write_text(d / "big_endian.ply",
             "ply\nformat binary_big_endian 1.0\nelement vertex 1\nproperty float x\nproperty float y\nproperty float "
             "z\nend_header\n");
  expect_error(d / "big_endian.ply", "binary_little_endian");
  write_text(d / "no_z.ply",
             "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nend_header\n1 2\n");
  expect_error(d / "no_z.ply", "x, y and z");
  write_text(d / "short.ply",
             "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float "
             "z\nend_header\n1 2 3\n");
  expect_error(d / "short.ply", "expected 3 rows");
  write_text(d / "trunc.ply",
             "ply\nformat binary_little_endian 1.0\nelement vertex 2\nproperty float x\nproperty float y\nproperty "
             "float z\nend_header\n12345678");
  expect_error(d / "trunc.ply", "truncated");
  write_text(d / "nodata.pcd", "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nPOINTS 1\n");
  expect_error(d / "nodata.pcd", "DATA");
  write_text(d / "compressed.pcd", "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nPOINTS 1\nDATA binary_compressed\n");
  expect_error(d / "compressed.pcd", "ascii or binary");
  write_text(d / "int.pcd", "FIELDS x y z\nSIZE 4 4 4\nTYPE I I I\nPOINTS 1\nDATA ascii\n1 2 3\n");
  expect_error(d / "int.pcd", "TYPE F");
  write_text(d / "text.pcd", "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nPOINTS 1\nDATA ascii\n1 two 3\n");
  expect_error(d / "text.pcd", "numbers");
  write_text(d / "empty.pcd", "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nPOINTS 0\nDATA ascii\n");
  expect_error(d / "empty.pcd", "at least one");
  write_text(d / "bad.bt", "not an octree");
  EXPECT_THROW((void)load_map(d / "bad.bt"), InputError);
}

TEST(MapLoader, OctomapFilesLoadThroughLoadMap) {
  const sim::BoxWorld w = sim::straight_stair(4);
  VoxelMap m;
  m.mark_occupied(w.rasterize(m.geometry()));
  const fs::path p = work_dir() / "stair.bt";
  save_octomap(m, p);
  EXPECT_EQ(occupied(load_map(p)), w.rasterize(m.geometry()));
}

// The CLI; registered with TRAVEXPLORER_PLAN_EXE by tests/planning/CMakeLists.txt.
int run(const std::string& args, std::string* err = nullptr) {
  const char* exe = std::getenv("TRAVEXPLORER_PLAN_EXE");
  const fs::path log = work_dir() / "stderr.txt";
  const int status =
      std::system((std::string("'") + exe + "' " + args + " > /dev/null 2> '" + log.string() + "'").c_str());
  if (err) {
    std::ifstream in(log);
    std::stringstream ss;
    ss << in.rdbuf();
    *err = ss.str();
  }
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

TEST(PlanCli, ExitCodesOnPlyPcdAndBtMaps) {
  if (std::getenv("TRAVEXPLORER_PLAN_EXE") == nullptr) GTEST_SKIP() << "run through ctest (plan_cli)";
  const sim::BoxWorld w = sim::straight_stair(6);
  const fs::path d = work_dir();
  write_ply(d / "stair.ply", world_points(w), true, false);
  write_pcd(d / "stair.pcd", world_points(w), false);
  VoxelMap m;
  m.mark_occupied(w.rasterize(m.geometry()));
  save_octomap(m, d / "stair.bt");
  std::ostringstream s, g;
  s << w.start.x() << ',' << w.start.y() << ',' << w.start.z();
  g << w.upper.x() << ',' << w.upper.y() << ',' << w.upper.z();
  for (const char* name : {"stair.ply", "stair.pcd", "stair.bt"}) {
    SCOPED_TRACE(name);
    const fs::path out = d / (std::string("out_") + name);
    fs::remove_all(out);
    std::string err;
    ASSERT_EQ(
        run((d / name).string() + " " + s.str() + " " + g.str() + " --out " + out.string() + " --format both", &err), 0)
        << err;
    ASSERT_TRUE(fs::exists(out / "path.csv"));
    ASSERT_TRUE(fs::exists(out / "path.json"));
    ASSERT_GT(fs::file_size(out / "path.png"), 1000u);
    // The CSV climbs from the ground floor to the upper floor.
    std::ifstream csv(out / "path.csv");
    std::string line;
    std::getline(csv, line);
    EXPECT_EQ(line, "index,x_m,y_m,z_m");
    double first_z = 1e9, last_z = -1e9, last_x = 0;
    int rows = 0;
    while (std::getline(csv, line)) {
      double i, x, y, z;
      char c;
      std::istringstream in(line);
      ASSERT_TRUE(in >> i >> c >> x >> c >> y >> c >> z) << line;
      if (rows++ == 0) first_z = z;
      last_z = z;
      last_x = x;
    }
    EXPECT_GT(rows, 20);
    EXPECT_NEAR(first_z, 0.0, 0.051);
    EXPECT_NEAR(last_z, w.upper.z(), 0.06);
    EXPECT_NEAR(last_x, w.upper.x(), 0.3);
  }
  const std::string map = (d / "stair.ply").string();
  std::string err;
  // No path: a goal on the ground floor behind a cut is not possible here, so
  // use a second, unconnected platform 0.4 m up (a cliff).
  const sim::BoxWorld c = sim::cliff(0.4);
  write_ply(d / "cliff.ply", world_points(c), false, false);
  EXPECT_EQ(run((d / "cliff.ply").string() + " -1.5,0,0 1.5,0,0.4 --out " + (d / "out_cliff").string(), &err), 1)
      << err;
  EXPECT_NE(err.find("no path"), std::string::npos) << err;
  // Bad input: exit 2 with the file named.
  EXPECT_EQ(run((d / "missing.ply").string() + " " + s.str() + " " + g.str(), &err), 2);
  EXPECT_NE(err.find("missing.ply"), std::string::npos) << err;
  write_text(d / "broken.pcd", "FIELDS x y\nSIZE 4 4\nTYPE F F\nPOINTS 1\nDATA ascii\n1 2\n");
  EXPECT_EQ(run((d / "broken.pcd").string() + " " + s.str() + " " + g.str(), &err), 2);
  EXPECT_NE(err.find("broken.pcd"), std::string::npos) << err;
  EXPECT_EQ(run(map + " 1,2 " + g.str(), &err), 2);
  EXPECT_NE(err.find("START"), std::string::npos) << err;
  EXPECT_EQ(run(map + " " + s.str() + " 0,0,5", &err), 2) << "goal in the air";
  EXPECT_NE(err.find("GOAL"), std::string::npos) << err;
  EXPECT_EQ(run(map + " 50,50,3 60,60,3", &err), 2) << "both off every surface";
  EXPECT_NE(err.find("support surface"), std::string::npos) << err;
}

}  // namespace
}  // namespace travexplorer
