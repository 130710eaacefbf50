#include "travexplorer/map/octomap_io.hpp"

#include <gtest/gtest.h>
#include <octomap/AbstractOcTree.h>
#include <octomap/OcTree.h>

#include <filesystem>
#include <fstream>
#include <functional>
#include <iterator>
#include <map>
#include <memory>
#include <random>
#include <set>
#include <string>
#include <unistd.h>

#include "travexplorer/sim/box_world.hpp"

namespace travexplorer {
namespace {

namespace fs = std::filesystem;

class TempDir {
 public:
  TempDir() {
    path_ = fs::temp_directory_path() /
            ("travexplorer_octomap_io_" + std::to_string(::getpid()) + "_" + std::to_string(counter_++));
    fs::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path_, ec);
  }
  fs::path operator/(const std::string& name) const { return path_ / name; }

 private:
  fs::path path_;
  static inline int counter_ = 0;
};

std::string read_bytes(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}
void write_bytes(const fs::path& p, const std::string& bytes) {
  std::ofstream out(p, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), std::streamsize(bytes.size()));
}

std::set<VoxelIndex> occupied_set(const VoxelMap& map) {
  std::set<VoxelIndex> out;
  map.for_each_occupied([&](const VoxelIndex& v) { out.insert(v); });
  return out;
}
std::set<VoxelIndex> free_set(const VoxelMap& map) {
  std::set<VoxelIndex> out;
  map.cells().for_each([&](const VoxelIndex& v, VoxelMap::Cell c) {
    if (c != VoxelMap::kUnknown && c < map.cell_occupied()) out.insert(v);
  });
  return out;
}
std::map<VoxelIndex, VoxelMap::Cell> known_cells(const VoxelMap& map) {
  std::map<VoxelIndex, VoxelMap::Cell> out;
  map.cells().for_each([&](const VoxelIndex& v, VoxelMap::Cell c) {
    if (c != VoxelMap::kUnknown) out.emplace(v, c);
  });
  return out;
}

// Leaf voxels of an OctoMap tree (pruned nodes expanded), split by OctoMap's
// own occupancy test.
void octree_sets(const octomap::OcTree& tree, std::set<VoxelIndex>& occupied, std::set<VoxelIndex>& free) {
  for (auto it = tree.begin_leafs(), end = tree.end_leafs(); it != end; ++it) {
    const octomap::OcTreeKey k = it.getIndexKey();
    const int side = 1 << (16 - int(it.getDepth()));
    const bool occ = tree.isNodeOccupied(*it);
    for (int z = 0; z < side; ++z)
      for (int y = 0; y < side; ++y)
        for (int x = 0; x < side; ++x) {
          const VoxelIndex v{int(k[0]) - 32768 + x, int(k[1]) - 32768 + y, int(k[2]) - 32768 + z};
          (occ ? occupied : free).insert(v);
        }
  }
}

// A map with occupied, free and unknown voxels and many distinct log-odds:
// several depth frames of a room, some voxels seen often, some once.
VoxelMap sample_map(double resolution_m = 0.05) {
  const sim::BoxWorld world = sim::room_with_table();
  VoxelMapConfig cfg;
  cfg.resolution_m = resolution_m;
  VoxelMap map(cfg);
  const CameraIntrinsics K = CameraIntrinsics::from_hfov(96, 72, 79.0);
  const Pose poses[] = {camera_pose({-1.5, -1.0, 0.88}, 0.3, 0.3), camera_pose({-1.5, -1.0, 0.88}, 0.5, 0.3),
                        camera_pose({2.0, 1.5, 0.88}, -2.5, 0.4), camera_pose({0.0, -2.0, 1.2}, 1.2, 0.6)};
  for (const Pose& T : poses) {
    const std::vector<float> depth = world.render_depth(K, T, 1000.0);
    map.integrate_depth({depth.data(), K.width, K.height}, K, T);
  }
  return map;
}

TEST(OctomapIo, OctomapKeysAreOurVoxelIndicesAndCentresCoincide) {
  for (double res : {0.05, 0.1, 0.02}) {
    octomap::OcTree tree(res);
    const GridGeometry grid(res);
    std::mt19937 rng(1);
    std::uniform_real_distribution<double> coord(-40.0, 40.0);
    std::uniform_int_distribution<int> cell(-600, 600);
    for (int i = 0; i < 20000; ++i) {
      // Random points, and points exactly on voxel boundaries.
      const Vec3 p =
          i % 2 ? Vec3(coord(rng), coord(rng), coord(rng)) : Vec3(cell(rng) * res, cell(rng) * res, cell(rng) * res);
      const VoxelIndex v = grid.index_of(p);
      const octomap::OcTreeKey k = tree.coordToKey(p.x(), p.y(), p.z());
      ASSERT_EQ(int(k[0]) - 32768, v.x);
      ASSERT_EQ(int(k[1]) - 32768, v.y);
      ASSERT_EQ(int(k[2]) - 32768, v.z);
      const Vec3 c = grid.center_of(v);
      EXPECT_NEAR(tree.keyToCoord(k[0]), c.x(), 1e-9);
      EXPECT_NEAR(tree.keyToCoord(k[1]), c.y(), 1e-9);
      EXPECT_NEAR(tree.keyToCoord(k[2]), c.z(), 1e-9);
    }
  }
}

TEST(OctomapIo, BinaryRoundTripKeepsTheOccupiedAndFreeSets) {
  TempDir dir;
  const VoxelMap map = sample_map();
  ASSERT_GT(map.num_occupied(), 500u);
  const fs::path path = dir / "room.bt";
  save_octomap(map, path);
  const VoxelMap loaded = load_octomap(path);
  EXPECT_DOUBLE_EQ(loaded.geometry().resolution_m(), 0.05);
  EXPECT_EQ(occupied_set(loaded), occupied_set(map));
  EXPECT_EQ(free_set(loaded), free_set(map));
  // Binary keeps only the state: occupied at p_max, free at p_min.
  loaded.cells().for_each([&](const VoxelIndex&, VoxelMap::Cell c) {
    if (c != VoxelMap::kUnknown) {
      EXPECT_TRUE(c == loaded.cell_max() || c == loaded.cell_min());
    }
  });
}

TEST(OctomapIo, FullRoundTripKeepsEveryLogOdds) {
  TempDir dir;
  const VoxelMap map = sample_map();
  const fs::path path = dir / "room.ot";
  save_octomap(map, path);
  const VoxelMap loaded = load_octomap(path);
  EXPECT_EQ(occupied_set(loaded), occupied_set(map));
  EXPECT_EQ(known_cells(loaded), known_cells(map));
  // Several distinct values survived, not just two states.
  std::set<VoxelMap::Cell> values;
  for (const auto& [v, c] : known_cells(loaded)) values.insert(c);
  EXPECT_GT(values.size(), 4u);
}

TEST(OctomapIo, ResolutionComesFromTheFileAndTheRestFromBase) {
  TempDir dir;
  const VoxelMap map = sample_map(0.1);
  const fs::path path = dir / "coarse.bt";
  save_octomap(map, path);
  VoxelMapConfig base;  // 0.05 m, replaced by the file's 0.1 m
  base.p_max = 0.95;
  const VoxelMap loaded = load_octomap(path, base);
  EXPECT_DOUBLE_EQ(loaded.geometry().resolution_m(), 0.1);
  EXPECT_DOUBLE_EQ(loaded.config().p_max, 0.95);
  EXPECT_EQ(occupied_set(loaded), occupied_set(map));
}

TEST(OctomapIo, SavedFilesOpenInOctomapWithTheSameVoxels) {
  TempDir dir;
  const VoxelMap map = sample_map();
  const fs::path bt = dir / "room.bt", ot = dir / "room.ot";
  save_octomap(map, bt);
  save_octomap(map, ot);

  octomap::OcTree from_bt(0.1);
  ASSERT_TRUE(from_bt.readBinary(bt.string()));
  EXPECT_DOUBLE_EQ(from_bt.getResolution(), 0.05);
  std::set<VoxelIndex> occ, fr;
  octree_sets(from_bt, occ, fr);
  EXPECT_EQ(occ, occupied_set(map));
  EXPECT_EQ(fr, free_set(map));
  EXPECT_LT(from_bt.getNumLeafNodes(), occ.size() + fr.size());  // equal siblings were pruned

  std::unique_ptr<octomap::AbstractOcTree> any(octomap::AbstractOcTree::read(ot.string()));
  auto* from_ot = dynamic_cast<octomap::OcTree*>(any.get());
  ASSERT_NE(from_ot, nullptr);
  size_t leaves = 0;
  for (auto it = from_ot->begin_leafs(), end = from_ot->end_leafs(); it != end; ++it) {
    const octomap::OcTreeKey k = it.getIndexKey();
    const int side = 1 << (16 - int(it.getDepth()));
    const VoxelIndex v0{int(k[0]) - 32768, int(k[1]) - 32768, int(k[2]) - 32768};
    for (int z = 0; z < side; ++z)
      for (int y = 0; y < side; ++y)
        for (int x = 0; x < side; ++x) {
          const VoxelIndex v = v0 + VoxelIndex{x, y, z};
          ASSERT_TRUE(map.is_known(v));
          EXPECT_NEAR(it->getLogOdds(), map.log_odds(v), 1e-3);
          ++leaves;
        }
  }
  EXPECT_EQ(leaves, map.num_known());
}

TEST(OctomapIo, LoadsPrunedTreesWrittenByOctomapItself) {
  TempDir dir;
  octomap::OcTree tree(0.05);
  // An aligned 16^3 free cube (prunes to one depth-12 leaf), a free 5x3x2 slab
  // at negative coordinates (partly pruned), and three occupied voxels.
  std::set<VoxelIndex> expect_free, expect_occ;
  auto key_of = [](const VoxelIndex& v) {
    return octomap::OcTreeKey(octomap::key_type(v.x + 32768), octomap::key_type(v.y + 32768),
                              octomap::key_type(v.z + 32768));
  };
  for (int z = 0; z < 16; ++z)
    for (int y = 0; y < 16; ++y)
      for (int x = 0; x < 16; ++x) expect_free.insert({32 + x, 16 + y, 0 + z});
  for (int z = -2; z < 0; ++z)
    for (int y = -3; y < 0; ++y)
      for (int x = -5; x < 0; ++x) expect_free.insert({x, y, z});
  expect_occ = {{3, 4, 5}, {-100, 7, -1}, {47, 31, 15}};
  for (const VoxelIndex& v : expect_occ) expect_free.erase(v);
  for (const VoxelIndex& v : expect_free) tree.updateNode(key_of(v), false);
  for (const VoxelIndex& v : expect_occ) tree.updateNode(key_of(v), true);
  tree.updateNode(key_of({47, 31, 15}), true);
  tree.prune();
  ASSERT_LT(tree.getNumLeafNodes(), expect_free.size() / 4);  // really pruned

  for (const char* name : {"octo.bt", "octo.ot"}) {
    const fs::path path = dir / name;
    if (std::string(name).ends_with(".bt"))
      ASSERT_TRUE(tree.writeBinaryConst(path.string()));
    else
      ASSERT_TRUE(tree.write(path.string()));
    VoxelMapConfig base;
    base.p_occupied = 0.6;  // OctoMap's one-hit log-odds (0.85) is occupied under this
    const VoxelMap loaded = load_octomap(path, base);
    EXPECT_EQ(occupied_set(loaded), expect_occ) << name;
    EXPECT_EQ(free_set(loaded), expect_free) << name;
    EXPECT_EQ(loaded.num_known(), expect_free.size() + expect_occ.size()) << name;
  }
}

TEST(OctomapIo, EmptyMapRoundTrips) {
  TempDir dir;
  const VoxelMap empty;
  for (const char* name : {"empty.bt", "empty.ot"}) {
    save_octomap(empty, dir / name);
    EXPECT_EQ(load_octomap(dir / name).num_known(), 0u) << name;
  }
}

void expect_input_error_naming(const std::function<void()>& f, const std::string& path, const char* what) {
  try {
    f();
    ADD_FAILURE() << what << ": no exception";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << what << ": " << e.what();
  } catch (const std::exception& e) {
    ADD_FAILURE() << what << ": wrong exception type: " << e.what();
  }
}

TEST(OctomapIo, MissingUnreadableOrWronglyNamedFilesThrowInputErrorNamingThePath) {
  TempDir dir;
  const fs::path missing = dir / "missing.bt";
  expect_input_error_naming([&] { (void)load_octomap(missing); }, missing.string(), "missing .bt");
  expect_input_error_naming([&] { (void)load_octomap(dir / "missing.ot"); }, (dir / "missing.ot").string(),
                            "missing .ot");
  const fs::path txt = dir / "map.txt";
  write_bytes(txt, "hello");
  expect_input_error_naming([&] { (void)load_octomap(txt); }, txt.string(), "load .txt");
  const VoxelMap map = sample_map();
  expect_input_error_naming([&] { save_octomap(map, dir / "map.pcd"); }, (dir / "map.pcd").string(), "save .pcd");
  const fs::path no_dir = dir / "no" / "such" / "dir" / "map.bt";
  expect_input_error_naming([&] { save_octomap(map, no_dir); }, no_dir.string(), "save into a missing dir");
  const fs::path a_dir = dir / "folder.bt";
  fs::create_directories(a_dir);
  expect_input_error_naming([&] { (void)load_octomap(a_dir); }, a_dir.string(), "directory");
}

TEST(OctomapIo, CorruptFilesThrowInputErrorNamingThePath) {
  TempDir dir;
  const VoxelMap map = sample_map();
  for (const char* ext : {".bt", ".ot"}) {
    const fs::path good = dir / (std::string("good") + ext);
    save_octomap(map, good);
    const std::string bytes = read_bytes(good);
    const size_t data = bytes.find("data\n") + 5;
    ASSERT_LT(data, bytes.size());
    std::vector<std::pair<std::string, std::string>> bad;
    bad.push_back({"empty file", ""});
    bad.push_back({"garbage", std::string(4096, '\x5a')});
    bad.push_back({"wrong magic", "# Not an octomap\n" + bytes.substr(bytes.find('\n') + 1)});
    bad.push_back({"no data line", bytes.substr(0, bytes.find("data\n"))});
    for (size_t cut : {data, data + 1, data + (bytes.size() - data) / 2, bytes.size() - 1})
      bad.push_back({"truncated at " + std::to_string(cut), bytes.substr(0, cut)});
    bad.push_back({"trailing bytes", bytes + "xyz"});
    {
      std::string s = bytes;
      const size_t at = s.find("size ");
      s.replace(at, s.find('\n', at) - at, "size 7");
      bad.push_back({"wrong node count", s});
    }
    {
      std::string s = bytes;
      const size_t at = s.find("res ");
      s.replace(at, s.find('\n', at) - at, "res -0.05");
      bad.push_back({"negative resolution", s});
    }
    {
      std::string s = bytes;
      for (size_t i = data; i < s.size(); i += 3) s[i] = char(0xFF);
      bad.push_back({"scrambled nodes", s});
    }
    for (const auto& [what, content] : bad) {
      const fs::path p = dir / ("bad" + std::string(ext));
      write_bytes(p, content);
      expect_input_error_naming([&] { (void)load_octomap(p); }, p.string(), (what + " " + ext).c_str());
    }
  }
  // An .ot of another tree type is refused by name.
  {
    const fs::path good = dir / "good.ot";
    std::string s = read_bytes(good);
    const size_t at = s.find("id ");
    s.replace(at, s.find('\n', at) - at, "id ColorOcTree");
    const fs::path p = dir / "color.ot";
    write_bytes(p, s);
    expect_input_error_naming([&] { (void)load_octomap(p); }, p.string(), "ColorOcTree");
  }
}

TEST(OctomapIo, MapsBeyondOctomapsKeyRangeAreRefused) {
  TempDir dir;
  VoxelMap map;
  const std::vector<VoxelIndex> far = {{40000, 0, 0}};
  map.mark_occupied(far);
  const fs::path p = dir / "far.bt";
  expect_input_error_naming([&] { save_octomap(map, p); }, p.string(), "key range");
}

}  // namespace
}  // namespace travexplorer
