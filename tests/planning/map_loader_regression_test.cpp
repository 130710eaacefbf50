// Regressions of the point-cloud loaders on hostile files (issue 10): header
// counts that lie, sizes and counts that are negative or huge, coordinates
// beyond float or the voxel index range. Each must be an InputError naming the
// file (or a dropped point), never std::length_error / bad_alloc or undefined
// behaviour (the asan preset runs this file under UBSan's float-cast checks).
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "travexplorer/planning/map_loader.hpp"

namespace fs = std::filesystem;
using namespace travexplorer;

namespace {

fs::path write(const std::string& name, const std::string& text) {
  const fs::path dir = fs::temp_directory_path() / ("travexplorer_map_loader_regression_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const fs::path p = dir / name;
  std::ofstream(p, std::ios::binary) << text;
  return p;
}

/// The message of the InputError `f` throws ("" when it throws nothing).
template <typename F>
std::string input_error(F&& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

const std::string kPlyHeader = "ply\nformat ascii 1.0\nelement vertex ";
const std::string kPlyProps = "\nproperty double x\nproperty double y\nproperty double z\nend_header\n";
const std::string kPcdHead = "VERSION 0.7\n";

TEST(MapLoaderRegression, HugeVertexCountIsATruncatedFileNotAnAllocationFailure) {
  const fs::path ply = write("huge.ply", kPlyHeader + "4611686018427387904" + kPlyProps + "0 0 0\n1 1 1\n");
  const std::string msg = input_error([&] { (void)load_point_cloud(ply); });
  EXPECT_NE(msg.find("huge.ply"), std::string::npos) << msg;
  EXPECT_NE(msg.find("rows"), std::string::npos) << msg;
  const fs::path pcd = write("huge.pcd", kPcdHead +
                                             "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\n"
                                             "POINTS 4611686018427387904\nDATA ascii\n0 0 0\n");
  const std::string msg2 = input_error([&] { (void)load_point_cloud(pcd); });
  EXPECT_NE(msg2.find("huge.pcd"), std::string::npos) << msg2;
}

TEST(MapLoaderRegression, CoordinatesBeyondFloatAreDroppedLikeNonFinitePoints) {
  const fs::path ply = write("big.ply", kPlyHeader + "3" + kPlyProps + "1e300 0 0\n0.5 0.25 1\n0 -1e300 0\n");
  const auto points = load_point_cloud(ply);
  ASSERT_EQ(points.size(), 1u);
  EXPECT_FLOAT_EQ(points[0].x(), 0.5f);
  EXPECT_FLOAT_EQ(points[0].z(), 1.0f);
  const fs::path pcd = write("big.pcd", kPcdHead +
                                            "FIELDS x y z\nSIZE 8 8 8\nTYPE F F F\nCOUNT 1 1 1\nPOINTS 2\n"
                                            "DATA ascii\n1e300 0 0\n1 2 3\n");
  const auto p2 = load_point_cloud(pcd);
  ASSERT_EQ(p2.size(), 1u);
  EXPECT_FLOAT_EQ(p2[0].y(), 2.0f);
}

TEST(MapLoaderRegression, NegativeOrHugeFieldSizesAndCountsAreRejectedNamingTheField) {
  const fs::path neg = write("neg.pcd", kPcdHead +
                                            "FIELDS x y z rgb\nSIZE 4 4 4 -4\nTYPE F F F U\nCOUNT 1 1 1 1\n"
                                            "POINTS 1\nDATA binary\n0123456789abcdef");
  std::string msg = input_error([&] { (void)load_point_cloud(neg); });
  EXPECT_NE(msg.find("neg.pcd"), std::string::npos) << msg;
  EXPECT_NE(msg.find("SIZE"), std::string::npos) << msg;
  EXPECT_NE(msg.find("rgb"), std::string::npos) << msg;
  const fs::path zero = write("zero.pcd", kPcdHead +
                                              "FIELDS x y z n\nSIZE 4 4 4 4\nTYPE F F F F\nCOUNT 1 1 1 0\n"
                                              "POINTS 1\nDATA ascii\n0 0 0\n");
  msg = input_error([&] { (void)load_point_cloud(zero); });
  EXPECT_NE(msg.find("COUNT"), std::string::npos) << msg;
  const fs::path big = write("bigcount.pcd", kPcdHead +
                                                 "FIELDS x y z h\nSIZE 4 4 4 4\nTYPE F F F F\n"
                                                 "COUNT 1 1 1 2000000000\nPOINTS 1\nDATA binary\n0123");
  msg = input_error([&] { (void)load_point_cloud(big); });
  EXPECT_NE(msg.find("COUNT"), std::string::npos) << msg;
}

TEST(MapLoaderRegression, PointsBeyondTheVoxelIndexRangeAreRejectedNamingThePoint) {
  const fs::path ply = write("far.ply", kPlyHeader + "2" + kPlyProps + "0 0 0\n1e30 0 0\n");
  const std::string msg = input_error([&] { (void)load_map(ply); });
  EXPECT_NE(msg.find("far.ply"), std::string::npos) << msg;
  EXPECT_NE(msg.find("point 1"), std::string::npos) << msg;
  // At the limit still loads.
  const fs::path ok = write("edge.ply", kPlyHeader + "2" + kPlyProps + "0 0 0\n99999 -99999 5\n");
  const VoxelMap map = load_map(ok);
  size_t occupied = 0;
  map.for_each_occupied([&](const VoxelIndex&) { ++occupied; });
  EXPECT_EQ(occupied, 2u);
}

}  // namespace
