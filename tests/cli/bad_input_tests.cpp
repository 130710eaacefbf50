// The bad-input suite of issue 10: travexplorer-atsp, travexplorer-plan and
// travexplorer-sim fed malformed and hostile inputs (truncated files, wrong
// types, NaN and huge numbers, missing fields, unreadable paths, an output
// directory that cannot be created). Every case asserts
//   - exit code 2 (usage / input error) or 1 (runtime failure: no path),
//     never a crash, a signal or a hang (each run has a time limit);
//   - exactly one line on stderr, naming the file and the field or option;
//   - no partial or corrupted output: the output directory holds exactly what
//     it held before (byte for byte), so nothing previously written is lost.
// Files are named *_tests.cpp so the generic glob of tests/CMakeLists.txt
// leaves them to tests/cli/CMakeLists.txt (they need the three executables).
#include <gtest/gtest.h>
#include <zlib.h>

#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <thread>
#include <vector>
#include <nlohmann/json.hpp>

#include "travexplorer/core/voxel_grid.hpp"
#include "travexplorer/map/octomap_io.hpp"
#include "travexplorer/sim/box_world.hpp"

namespace fs = std::filesystem;
using namespace travexplorer;

namespace {

const fs::path& work_dir() {
  static const fs::path dir = [] {
    const fs::path d = fs::path(TRAVEXPLORER_CLI_WORK_DIR) / std::to_string(::getpid());
    fs::remove_all(d);
    fs::create_directories(d);
    return d;
  }();
  return dir;
}

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

void write_file(const fs::path& p, const std::string& bytes) {
  fs::create_directories(p.parent_path());
  std::ofstream out(p, std::ios::binary | std::ios::trunc);
  out << bytes;
}

struct RunResult {
  int code = -1;         ///< exit status, 128 + signal, or -1 on timeout
  std::string out, err;  ///< stdout, stderr
};

/// Runs `exe args...` with a wall-time limit (a hang is a failure, not a stuck suite).
RunResult run(const std::string& exe, const std::vector<std::string>& args, int timeout_s = 300) {
  static int counter = 0;
  const fs::path base = work_dir() / ("proc_" + std::to_string(counter++));
  std::vector<std::string> copy{exe};
  copy.insert(copy.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (std::string& a : copy) argv.push_back(a.data());
  argv.push_back(nullptr);
  const std::string out_path = base.string() + ".out", err_path = base.string() + ".err";
  const pid_t pid = ::fork();
  if (pid == 0) {
    const int o = ::open(out_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    const int e = ::open(err_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    ::dup2(o, 1);
    ::dup2(e, 2);
    ::execv(argv[0], argv.data());
    ::_exit(127);
  }
  RunResult r;
  int status = 0;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(timeout_s);
  while (true) {
    const pid_t w = ::waitpid(pid, &status, WNOHANG);
    if (w == pid) {
      r.code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
      break;
    }
    if (std::chrono::steady_clock::now() > deadline) {
      ::kill(pid, SIGKILL);
      ::waitpid(pid, &status, 0);
      r.code = -1;
      break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  r.out = slurp(out_path);
  r.err = slurp(err_path);
  fs::remove(out_path);
  fs::remove(err_path);
  return r;
}

/// Every regular file under `dir` with its bytes (empty map if `dir` is missing).
std::map<std::string, std::string> snapshot(const fs::path& dir) {
  std::map<std::string, std::string> files;
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) return files;
  for (const auto& e : fs::recursive_directory_iterator(dir))
    if (e.is_regular_file())
      files[fs::relative(e.path(), dir).string()] = slurp(e.path());
    else if (e.is_directory())
      files[fs::relative(e.path(), dir).string() + "/"] = "";
  return files;
}

/// The checks shared by every case: the exit code, one stderr line holding
/// every needle, and `out_dir` left exactly as it was.
void expect_rejected(const std::string& exe, const std::vector<std::string>& args, int expected_code,
                     const std::vector<std::string>& needles, const fs::path& out_dir) {
  const auto before = snapshot(out_dir);
  const bool existed = fs::exists(out_dir);
  const RunResult r = run(exe, args);
  std::string cmd = fs::path(exe).filename().string();
  for (const auto& a : args) cmd += " " + a;
  SCOPED_TRACE(cmd);
  EXPECT_EQ(r.code, expected_code) << "stderr: " << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << "expected one message, got: " << r.err;
  for (const std::string& n : needles)
    EXPECT_NE(r.err.find(n), std::string::npos) << "expected \"" << n << "\" in: " << r.err;
  EXPECT_EQ(r.err.find("AddressSanitizer"), std::string::npos);
  EXPECT_EQ(r.err.find("runtime error"), std::string::npos);
  EXPECT_EQ(fs::exists(out_dir), existed) << out_dir << " was created or removed";
  EXPECT_TRUE(snapshot(out_dir) == before) << out_dir << " changed";
}

bool is_root() { return ::geteuid() == 0; }

std::string gunzip(const fs::path& p) {
  gzFile f = gzopen(p.c_str(), "rb");
  EXPECT_NE(f, nullptr) << p;
  std::string out;
  char buf[1 << 16];
  for (int n; (n = gzread(f, buf, sizeof buf)) > 0;) out.append(buf, size_t(n));
  gzclose(f);
  return out;
}

// ---- travexplorer-atsp -------------------------------------------------------

const std::string kAtsp = TRAVEXPLORER_ATSP_EXE;

std::string atsp_text(const std::string& header_extra, const std::string& section) {
  return "NAME: t5\nTYPE: ATSP\n" + header_extra + "EDGE_WEIGHT_TYPE: EXPLICIT\nEDGE_WEIGHT_FORMAT: FULL_MATRIX\n" +
         "EDGE_WEIGHT_SECTION\n" + section + "EOF\n";
}
const std::string kMatrix5 = "0 3 5 48 48\n3 0 3 48 48\n5 3 0 72 72\n48 48 74 0 0\n48 48 74 0 0\n";

class AtspBadInput : public ::testing::Test {
 protected:
  fs::path dir_ = work_dir() / "atsp";
  fs::path out_ = dir_ / "out";
  fs::path tour_ = out_ / "t5.tour";
  void SetUp() override {
    fs::create_directories(out_);
    write_file(dir_ / "good.atsp", atsp_text("DIMENSION: 5\n", kMatrix5));
    // A tour written by an earlier, good run: nothing below may touch it.
    const RunResult r = run(kAtsp, {(dir_ / "good.atsp").string(), "--tour-out", tour_.string(), "--time-limit", "1"});
    ASSERT_EQ(r.code, 0) << r.err;
    ASSERT_NE(slurp(tour_).find("TOUR_SECTION"), std::string::npos);
  }
  /// Rejects `text` (written to `name`) with --tour-out over the existing tour.
  void expect_file_rejected(const std::string& name, const std::string& text, const std::vector<std::string>& needles) {
    write_file(dir_ / name, text);
    std::vector<std::string> n{name};
    n.insert(n.end(), needles.begin(), needles.end());
    expect_rejected(kAtsp, {(dir_ / name).string(), "--tour-out", tour_.string()}, 2, n, out_);
  }
};

TEST_F(AtspBadInput, TruncatedMissingFieldsWrongTypesAndHugeNumbersExitTwo) {
  expect_file_rejected("truncated.atsp", atsp_text("DIMENSION: 5\n", "0 3 5 48 48\n3 0 3\n"), {"EDGE_WEIGHT_SECTION"});
  expect_file_rejected("cut_header.atsp", "NAME: t5\nTYPE: AT", {"TYPE"});
  expect_file_rejected("no_dimension.atsp", atsp_text("", kMatrix5), {"DIMENSION"});
  expect_file_rejected("word_dimension.atsp", atsp_text("DIMENSION: five\n", kMatrix5), {"DIMENSION"});
  expect_file_rejected("huge_dimension.atsp", atsp_text("DIMENSION: 99999999999999\n", kMatrix5), {"DIMENSION"});
  expect_file_rejected("negative_dimension.atsp", atsp_text("DIMENSION: -5\n", kMatrix5), {"DIMENSION"});
  expect_file_rejected("word_weight.atsp", atsp_text("DIMENSION: 5\n", "0 3 five 48 48\n" + kMatrix5.substr(13)),
                       {"EDGE_WEIGHT_SECTION"});
  expect_file_rejected("nan_weight.atsp", atsp_text("DIMENSION: 5\n", "0 3 nan 48 48\n" + kMatrix5.substr(12)),
                       {"EDGE_WEIGHT_SECTION"});
  expect_file_rejected("huge_weight.atsp", atsp_text("DIMENSION: 5\n", "0 3 1e300 48 48\n" + kMatrix5.substr(12)),
                       {"EDGE_WEIGHT_SECTION"});
  expect_file_rejected(
      "nan_coord.tsp",
      "NAME: c\nTYPE: TSP\nDIMENSION: 3\nEDGE_WEIGHT_TYPE: EUC_2D\nNODE_COORD_SECTION\n1 0 0\n2 nan 1\n3 1 1\nEOF\n",
      {"NODE_COORD_SECTION"});
  expect_file_rejected("inf_coord.tsp",
                       "NAME: c\nTYPE: TSP\nDIMENSION: 3\nEDGE_WEIGHT_TYPE: EUC_2D\nNODE_COORD_SECTION\n1 0 0\n2 1e308 "
                       "1\n3 -1e308 1\nEOF\n",
                       {"NODE_COORD_SECTION"});
  expect_file_rejected("unknown_type.atsp", "NAME: x\nTYPE: CVRP\nDIMENSION: 2\n", {"TYPE"});
  expect_file_rejected("empty.atsp", "", {});
  std::string binary(512, '\0');
  for (size_t i = 0; i < binary.size(); ++i) binary[i] = char((i * 37 + 11) & 0xff);
  expect_file_rejected("binary.atsp", binary, {});
}

TEST_F(AtspBadInput, UnreadablePathsAndBadOptionsExitTwo) {
  write_file(dir_ / "good.atsp", atsp_text("DIMENSION: 5\n", kMatrix5));
  const std::string good = (dir_ / "good.atsp").string();
  expect_rejected(kAtsp, {(dir_ / "missing.atsp").string(), "--tour-out", tour_.string()}, 2, {"missing.atsp"}, out_);
  expect_rejected(kAtsp, {dir_.string(), "--tour-out", tour_.string()}, 2, {dir_.filename().string()}, out_);
  if (!is_root()) {
    write_file(dir_ / "locked.atsp", atsp_text("DIMENSION: 5\n", kMatrix5));
    fs::permissions(dir_ / "locked.atsp", fs::perms::none);
    expect_rejected(kAtsp, {(dir_ / "locked.atsp").string()}, 2, {"locked.atsp"}, out_);
    fs::permissions(dir_ / "locked.atsp", fs::perms::owner_all);
  }
  // A tour file below a regular file can never be created (even for root).
  write_file(dir_ / "plainfile", "x");
  expect_rejected(kAtsp, {good, "--tour-out", (dir_ / "plainfile" / "t.tour").string()}, 2, {"plainfile"}, out_);
  EXPECT_EQ(slurp(dir_ / "plainfile"), "x");
  // Options: wrong types, NaN, huge and negative values.
  expect_rejected(kAtsp, {good, "--time-limit", "soon", "--tour-out", tour_.string()}, 2, {"--time-limit"}, out_);
  expect_rejected(kAtsp, {good, "--time-limit", "nan", "--tour-out", tour_.string()}, 2, {"time_limit"}, out_);
  expect_rejected(kAtsp, {good, "--time-limit", "-1", "--tour-out", tour_.string()}, 2, {"time_limit"}, out_);
  expect_rejected(kAtsp, {good, "--runs", "0", "--tour-out", tour_.string()}, 2, {"runs"}, out_);
  expect_rejected(kAtsp, {good, "--runs", "99999999999999999999", "--tour-out", tour_.string()}, 2, {"--runs"}, out_);
  expect_rejected(kAtsp, {good, "--no-such-option"}, 2, {"--no-such-option"}, out_);
  expect_rejected(kAtsp, {}, 2, {"file"}, out_);
}

// ---- travexplorer-plan -------------------------------------------------------

const std::string kPlan = TRAVEXPLORER_PLAN_EXE;

std::string ply_ascii(const std::vector<Vec3>& pts, size_t declared) {
  std::ostringstream out;
  out << "ply\nformat ascii 1.0\nelement vertex " << declared
      << "\nproperty float x\nproperty float y\nproperty float z\nend_header\n";
  for (const Vec3& p : pts) out << p.x() << ' ' << p.y() << ' ' << p.z() << '\n';
  return out.str();
}

class PlanBadInput : public ::testing::Test {
 protected:
  fs::path dir_ = work_dir() / "plan";
  fs::path out_ = dir_ / "out";
  std::string start_, goal_, ply_;
  void SetUp() override {
    const travexplorer::sim::BoxWorld w = travexplorer::sim::straight_stair(4);
    const GridGeometry g(0.05);
    std::vector<Vec3> pts;
    for (const VoxelIndex& v : w.rasterize(g)) pts.push_back(g.center_of(v));
    points_ = pts;
    ply_ = (dir_ / "stair.ply").string();
    write_file(ply_, ply_ascii(pts, pts.size()));
    std::ostringstream s, t;
    s << w.start.x() << ',' << w.start.y() << ',' << w.start.z();
    t << w.upper.x() << ',' << w.upper.y() << ',' << w.upper.z();
    start_ = s.str();
    goal_ = t.str();
    // Results of an earlier, good run: nothing below may touch them.
    const RunResult r = run(kPlan, {ply_, start_, goal_, "--out", out_.string(), "--format", "both"});
    ASSERT_EQ(r.code, 0) << r.err;
    ASSERT_TRUE(fs::exists(out_ / "path.csv") && fs::exists(out_ / "path.json") && fs::exists(out_ / "path.png"));
  }
  std::vector<Vec3> points_;
  std::vector<std::string> args(const std::string& map, const std::string& s, const std::string& g) const {
    return {map, s, g, "--out", out_.string(), "--format", "both"};
  }
  void expect_map_rejected(const std::string& name, const std::string& bytes, const std::vector<std::string>& needles) {
    write_file(dir_ / name, bytes);
    std::vector<std::string> n{name};
    n.insert(n.end(), needles.begin(), needles.end());
    expect_rejected(kPlan, args((dir_ / name).string(), start_, goal_), 2, n, out_);
  }
};

TEST_F(PlanBadInput, MalformedMapFilesExitTwoNamingTheFile) {
  const std::string good = slurp(ply_);
  expect_map_rejected("truncated.ply", good.substr(0, good.size() / 2), {"vertex"});
  expect_map_rejected("header_only.ply", good.substr(0, good.find("end_header")), {"end_header"});
  expect_map_rejected("overcount.ply", ply_ascii(points_, points_.size() * 1000), {"vertex"});
  expect_map_rejected("huge_count.ply", ply_ascii(points_, size_t(1) << 62), {"vertex"});
  expect_map_rejected("word.ply", ply_ascii({Vec3(0, 0, 0)}, 1) + "", {});
  {
    std::string text = ply_ascii(points_, points_.size());
    text.replace(text.find("end_header\n") + 11, 1, "x");  // first coordinate is not a number
    expect_map_rejected("not_a_number.ply", text, {});
  }
  expect_map_rejected("all_nan.ply",
                      "ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\n"
                      "property float z\nend_header\nnan nan nan\nnan 0 0\n",
                      {"finite point"});
  expect_map_rejected("huge_coordinate.ply", ply_ascii({Vec3(1e30, 0, 0), Vec3(0, 0, 0), Vec3(-1e30, 5, 1)}, 3), {});
  expect_map_rejected("no_z.ply",
                      "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nend_header\n0 0\n",
                      {"z"});
  expect_map_rejected("big_endian.ply",
                      "ply\nformat binary_big_endian 1.0\nelement vertex 1\nproperty float x\nproperty float y\n"
                      "property float z\nend_header\n012345678901",
                      {"format"});
  expect_map_rejected("bad_type.pcd",
                      "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F X\nCOUNT 1 1 1\nWIDTH 1\nHEIGHT 1\nPOINTS 1\n"
                      "DATA ascii\n0 0 0\n",
                      {"TYPE"});
  expect_map_rejected(
      "short_binary.pcd",
      "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 100\nHEIGHT 1\nPOINTS 100\n"
      "DATA binary\n0123456789ab",
      {});
  expect_map_rejected("compressed.pcd",
                      "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 1\nHEIGHT 1\nPOINTS 1\n"
                      "DATA binary_compressed\n0123456789ab",
                      {"DATA"});
  expect_map_rejected("garbage.bt", std::string(300, '\x7f'), {});
  {
    VoxelMap m;
    m.mark_occupied(travexplorer::sim::straight_stair(4).rasterize(m.geometry()));
    save_octomap(m, dir_ / "full.bt");
    const std::string bt = slurp(dir_ / "full.bt");
    expect_map_rejected("truncated.bt", bt.substr(0, bt.size() * 2 / 3), {});
    std::string wrong_res = bt;
    const size_t pos = wrong_res.find("res ");
    ASSERT_NE(pos, std::string::npos);
    wrong_res.replace(pos, wrong_res.find('\n', pos) - pos, "res nan");
    expect_map_rejected("nan_resolution.bt", wrong_res, {});
  }
  expect_map_rejected("map.xyz", "0 0 0\n", {".xyz"});
  expect_map_rejected("empty.pcd", "", {});
}

TEST_F(PlanBadInput, BadPointsPathsAndOptionsExitTwoAndNoPathExitsOne) {
  expect_rejected(kPlan, args(ply_, "1,2", goal_), 2, {"START"}, out_);
  expect_rejected(kPlan, args(ply_, start_, "nan,0,0"), 2, {"GOAL"}, out_);
  expect_rejected(kPlan, args(ply_, "1e400,0,0", goal_), 2, {"START"}, out_);
  expect_rejected(kPlan, args(ply_, "1e30,0,0", goal_), 2, {"START"}, out_);
  expect_rejected(kPlan, args(ply_, "a,b,c", goal_), 2, {"START"}, out_);
  // A start far off the map: a clear input error naming the point.
  expect_rejected(kPlan, args(ply_, "50,50,0", goal_), 2, {"START"}, out_);
  expect_rejected(kPlan, args((dir_ / "missing.ply").string(), start_, goal_), 2, {"missing.ply"}, out_);
  expect_rejected(kPlan, args(dir_.string(), start_, goal_), 2, {dir_.filename().string()}, out_);
  if (!is_root()) {
    write_file(dir_ / "locked.ply", slurp(ply_));
    fs::permissions(dir_ / "locked.ply", fs::perms::none);
    expect_rejected(kPlan, args((dir_ / "locked.ply").string(), start_, goal_), 2, {"locked.ply"}, out_);
    fs::permissions(dir_ / "locked.ply", fs::perms::owner_all);
  }
  // An output directory that cannot be created: below a regular file.
  write_file(dir_ / "plainfile", "x");
  const fs::path below = dir_ / "plainfile" / "out";
  expect_rejected(kPlan, {ply_, start_, goal_, "--out", below.string()}, 2, {"plainfile"}, out_);
  EXPECT_EQ(slurp(dir_ / "plainfile"), "x");
  expect_rejected(kPlan, {ply_, start_, goal_, "--out", out_.string(), "--format", "xml"}, 2, {"--format"}, out_);
  expect_rejected(kPlan, {ply_, start_, goal_, "--out", out_.string(), "--resolution", "-1"}, 2, {"--resolution"},
                  out_);
  expect_rejected(kPlan, {ply_, start_, goal_, "--out", out_.string(), "--resolution", "nan"}, 2, {"resolution"}, out_);
  expect_rejected(kPlan, {ply_, start_}, 2, {"GOAL"}, out_);
  // No path (runtime outcome, exit 1): the goal on a platform with no way up.
  {
    std::vector<Vec3> pts;
    const GridGeometry g(0.05);
    for (int i = -20; i <= 20; ++i)
      for (int j = -20; j <= 20; ++j) {
        pts.push_back(g.center_of(VoxelIndex{i, j, -1}));       // ground floor
        pts.push_back(g.center_of(VoxelIndex{i + 80, j, 29}));  // an island 1.5 m up
      }
    write_file(dir_ / "island.ply", ply_ascii(pts, pts.size()));
    expect_rejected(kPlan, args((dir_ / "island.ply").string(), "0,0,0", "4,0,1.5"), 1, {"no path", "island.ply"},
                    out_);
  }
}

// ---- travexplorer-sim --------------------------------------------------------

const std::string kSim = TRAVEXPLORER_SIM_EXE;
const fs::path kBundled = fs::path(TRAVEXPLORER_SOURCE_DIR) / "data" / "benchmark" / "default";

class SimBadInput : public ::testing::Test {
 protected:
  fs::path dir_ = work_dir() / "sim";
  /// The --out of every bad run: it does not exist and must not be created.
  fs::path out_ = dir_ / "never_created";
  nlohmann::json episodes_;
  void SetUp() override {
    ASSERT_TRUE(fs::exists(kBundled / "episodes.json.gz")) << kBundled;
    episodes_ = nlohmann::json::parse(gunzip(kBundled / "episodes.json.gz"));
    episodes_["episodes"] = nlohmann::json::array({episodes_["episodes"][0]});
    fs::create_directories(dir_);
  }
  std::vector<std::string> args(const fs::path& episodes, const std::vector<std::string>& extra = {}) const {
    std::vector<std::string> a{"run",
                               "--episodes",
                               episodes.string(),
                               "--scenes-dir",
                               (kBundled / "scenes").string(),
                               "--perception",
                               "perfect",
                               "--max-steps",
                               "5",
                               "--jobs",
                               "1",
                               "--quiet",
                               "--out",
                               out_.string()};
    a.insert(a.end(), extra.begin(), extra.end());
    return a;
  }
  /// Writes `j` as <name> and expects the run to be rejected naming the file and `needles`.
  void expect_json_rejected(const std::string& name, const nlohmann::json& j, const std::vector<std::string>& needles) {
    write_file(dir_ / name, j.dump());
    std::vector<std::string> n{name};
    n.insert(n.end(), needles.begin(), needles.end());
    expect_rejected(kSim, args(dir_ / name), 2, n, out_);
  }
};

TEST_F(SimBadInput, MalformedEpisodeFilesExitTwoNamingFileAndField) {
  const std::string gz = slurp(kBundled / "episodes.json.gz");
  write_file(dir_ / "truncated.json.gz", gz.substr(0, gz.size() / 2));
  expect_rejected(kSim, args(dir_ / "truncated.json.gz"), 2, {"truncated.json.gz"}, out_);
  write_file(dir_ / "not_gzip.json.gz", "{\"episodes\": []}");
  expect_rejected(kSim, args(dir_ / "not_gzip.json.gz"), 2, {"not_gzip.json.gz"}, out_);
  const std::string text = episodes_.dump();
  write_file(dir_ / "cut.json", text.substr(0, text.size() / 3));
  expect_rejected(kSim, args(dir_ / "cut.json"), 2, {"cut.json"}, out_);

  nlohmann::json j = episodes_;
  j["episodes"][0]["start_position"] = "upstairs";
  expect_json_rejected("wrong_type.json", j, {"episodes[0].start_position"});
  j = episodes_;
  j["episodes"][0]["start_position"] = {1.0, 2.0};
  expect_json_rejected("short_position.json", j, {"episodes[0].start_position"});
  j = episodes_;
  j["episodes"][0].erase("scene_id");
  expect_json_rejected("missing_scene.json", j, {"episodes[0].scene_id"});
  j = episodes_;
  j["episodes"][0].erase("object_category");
  expect_json_rejected("missing_category.json", j, {"episodes[0].object_category"});
  j = episodes_;
  j["episodes"] = {{"episode_id", "0"}};
  expect_json_rejected("episodes_object.json", j, {"episodes"});
  j = episodes_;
  j["episodes"][0]["info"]["start_floor"] = "ground";
  expect_json_rejected("floor_string.json", j, {"episodes[0].info.start_floor"});
  j = episodes_;
  j["episodes"][0]["info"]["building_seed"] = -3.5;
  expect_json_rejected("seed_negative.json", j, {"episodes[0].info.building_seed"});
  j = episodes_;
  j["episodes"][0]["info"]["start_floor"] = 1e300;
  expect_json_rejected("floor_huge.json", j, {"episodes[0].info.start_floor"});
  {
    // NaN and infinity are not JSON; a huge exponent parses to infinity.
    std::string huge = episodes_.dump();
    const std::string key = "\"start_position\":[";
    const size_t p = huge.find(key);
    ASSERT_NE(p, std::string::npos);
    huge.insert(p + key.size(), "1e999,");
    huge.erase(huge.find(',', p + key.size() + 6),
               huge.find(',', huge.find(',', p + key.size() + 6) + 1) - huge.find(',', p + key.size() + 6));
    write_file(dir_ / "huge_position.json", huge);
    expect_rejected(kSim, args(dir_ / "huge_position.json"), 2, {"huge_position.json", "1e999"}, out_);
    std::string nan = episodes_.dump();
    nan.replace(nan.find(key) + key.size(), 0, "NaN,");
    write_file(dir_ / "nan_position.json", nan);
    expect_rejected(kSim, args(dir_ / "nan_position.json"), 2, {"nan_position.json"}, out_);
  }
  j = episodes_;
  j["goals_by_category"] = nlohmann::json::array();
  expect_json_rejected("goals_array.json", j, {"goals_by_category"});
  j = episodes_;
  for (auto& [key, goals] : j["goals_by_category"].items()) goals[0]["position"] = {0.0, "x", 0.0};
  expect_json_rejected("goal_position.json", j, {"goals_by_category.", ".position"});
  j = episodes_;
  j["travexplorer_generator"]["agent"]["radius_m"] = "wide";
  expect_json_rejected("generator_type.json", j, {"radius_m"});
  j = episodes_;
  j["travexplorer_generator"]["agent"]["radius_m"] = -1.0;
  expect_json_rejected("generator_value.json", j, {"radius_m"});
  expect_rejected(kSim, args(dir_ / "missing.json.gz"), 2, {"missing.json.gz"}, out_);
  expect_rejected(kSim, args(dir_), 2, {dir_.filename().string()}, out_);
}

// Found by this test: travexplorer-sim used to load scenes lazily, after it
// had created --out and written run.json / config.yaml, so a corrupt scene
// left a partial output directory. The runner now loads every selected scene
// first; out_ must not exist afterwards.
TEST_F(SimBadInput, MissingOrCorruptScenesExitTwoNamingTheSceneFile) {
  // A scene id that resolves to nothing.
  nlohmann::json j = episodes_;
  const std::string scene = j["episodes"][0]["scene_id"];
  j["episodes"][0]["scene_id"] = "gen-9999/gen-9999.glb";
  std::map<std::string, nlohmann::json> renamed;
  for (auto& [key, goals] : j["goals_by_category"].items()) {
    std::string k = key;
    const std::string stem = fs::path(scene).filename().string();
    if (k.rfind(stem, 0) == 0) renamed["gen-9999.glb" + k.substr(stem.size())] = goals;
  }
  for (auto& [k, g] : renamed) j["goals_by_category"][k] = g;
  expect_json_rejected("no_scene.json", j, {"gen-9999"});
  // A copy of the scene directory with a corrupt semantic table / mesh.
  const fs::path scenes = dir_ / "scenes";
  const fs::path src = kBundled / "scenes" / fs::path(scene).parent_path();
  const fs::path dst = scenes / fs::path(scene).parent_path();
  fs::create_directories(dst);
  const std::string stem = fs::path(scene).stem().string();
  for (const char* ext : {".glb", ".semantic.glb", ".semantic.txt"})
    fs::copy_file(src / (stem + ext), dst / (stem + ext), fs::copy_options::overwrite_existing);
  write_file(dir_ / "one.json", episodes_.dump());
  auto scene_args = [&] {
    std::vector<std::string> a = args(dir_ / "one.json");
    for (size_t i = 0; i + 1 < a.size(); ++i)
      if (a[i] == "--scenes-dir") a[i + 1] = scenes.string();
    return a;
  };
  const std::string table = slurp(src / (stem + ".semantic.txt"));
  write_file(dst / (stem + ".semantic.txt"), table.substr(0, table.size() / 2) + "\n12,ZZZZZZ,\"chair\",1\n");
  expect_rejected(kSim, scene_args(), 2, {stem + ".semantic.txt"}, out_);
  write_file(dst / (stem + ".semantic.txt"), "not a table\n");
  expect_rejected(kSim, scene_args(), 2, {stem + ".semantic.txt", "header"}, out_);
  write_file(dst / (stem + ".semantic.txt"), table);
  const std::string glb = slurp(src / (stem + ".semantic.glb"));
  write_file(dst / (stem + ".semantic.glb"), glb.substr(0, glb.size() / 2));
  expect_rejected(kSim, scene_args(), 2, {stem + ".semantic.glb"}, out_);
}

TEST_F(SimBadInput, BadConfigsOptionsAndOutputDirectoriesExitTwo) {
  write_file(dir_ / "one.json", episodes_.dump());
  const fs::path one = dir_ / "one.json";
  auto with_config = [&](const std::string& name, const std::string& yaml, const std::vector<std::string>& needles) {
    write_file(dir_ / name, yaml);
    std::vector<std::string> n{name};
    n.insert(n.end(), needles.begin(), needles.end());
    expect_rejected(kSim, args(one, {"--config", (dir_ / name).string()}), 2, n, out_);
  };
  with_config("cut.yaml", "map:\n  resolution_m: 0.05\ntraversability:\n  h_min_m: [0.1,", {});
  with_config("list.yaml", "map:\n  resolution_m: [0.05, 0.1]\n", {"map.resolution_m"});
  with_config("word.yaml", "map:\n  resolution_m: fine\n", {"map.resolution_m"});
  with_config("nan.yaml", "map:\n  resolution_m: .nan\n", {"map.resolution_m"});
  with_config("inf.yaml", "esdf:\n  max_distance_m: 1e999\n", {"esdf.max_distance_m"});
  with_config("huge_int.yaml", "traversability:\n  n_enter: 99999999999\n", {"traversability.n_enter"});
  with_config("negative_seed.yaml", "tour:\n  atsp:\n    seed: -1\n", {"tour.atsp.seed"});
  with_config("unknown.yaml", "map:\n  resolution_cm: 5\n", {"map.resolution_cm"});
  with_config("section_scalar.yaml", "map: 5\n", {"map"});
  with_config("top_list.yaml", "- map\n- esdf\n", {});
  with_config("complex_key.yaml", "? [map, esdf]\n: {resolution_m: 0.05}\n", {});
  with_config("bool.yaml", "method:\n  value_map: maybe\n", {"method.value_map"});
  with_config("method.yaml", "method:\n  name: teleport\n", {"method.name"});
  with_config("range.yaml", "map:\n  p_hit: 1.5\n", {"p_hit"});
  with_config("derived.yaml", "traversability:\n  max_climb_m: 0.25\n", {"derived.yaml:2", "robot.max_climb_m"});
  // A valid body that is not the simulated agent's (the episodes were generated for a 0.2 m climb).
  with_config("other_body.yaml", "robot:\n  max_climb_m: 0.15\n", {"robot.max_climb_m", "simulated agent"});
  expect_rejected(kSim, args(one, {"--config", (dir_ / "none.yaml").string()}), 2, {"none.yaml"}, out_);
  expect_rejected(kSim, args(one, {"--config", dir_.string()}), 2, {dir_.filename().string()}, out_);
  // Options.
  expect_rejected(kSim, args(one, {"--max-steps", "-4"}), 2, {"max-steps"}, out_);
  expect_rejected(kSim, args(one, {"--max-steps", "many"}), 2, {"--max-steps"}, out_);
  expect_rejected(kSim, args(one, {"--jobs", "99999999999999999999"}), 2, {"--jobs"}, out_);
  expect_rejected(kSim, args(one, {"--shard", "1/0"}), 2, {"--shard"}, out_);
  expect_rejected(kSim, args(one, {"--shard", "a/b"}), 2, {"--shard"}, out_);
  // An output directory that cannot be created: below a regular file.
  write_file(dir_ / "plainfile", "x");
  std::vector<std::string> a = args(one);
  for (size_t i = 0; i + 1 < a.size(); ++i)
    if (a[i] == "--out") a[i + 1] = (dir_ / "plainfile" / "out").string();
  expect_rejected(kSim, a, 2, {"--out", "plainfile"}, out_);
  EXPECT_EQ(slurp(dir_ / "plainfile"), "x");
  // A result directory of an earlier run (without --resume / --force) is kept
  // as it is, also when this run's input is bad or its parameters differ.
  const fs::path kept = dir_ / "kept";
  write_file(kept / "results.jsonl", "{\"episode_id\": \"0\", \"success\": true}\n");
  write_file(kept / "summary.json", "{\"episodes\": 1}\n");
  std::vector<std::string> into_kept = args(one);
  for (size_t i = 0; i + 1 < into_kept.size(); ++i)
    if (into_kept[i] == "--out") into_kept[i + 1] = kept.string();
  expect_rejected(kSim, into_kept, 2, {"results.jsonl", "--resume"}, kept);
  std::vector<std::string> resume = into_kept;
  resume.push_back("--resume");
  expect_rejected(kSim, resume, 2, {"run.json"}, kept);
  into_kept.insert(into_kept.end(), {"--config", (dir_ / "nan.yaml").string()});
  expect_rejected(kSim, into_kept, 2, {"nan.yaml", "map.resolution_m"}, kept);
}

}  // namespace
