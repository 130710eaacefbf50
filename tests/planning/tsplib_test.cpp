// TSPLIB reader/writer: the bundled files, every supported format against
// hand-computed matrices, and errors that name the file and line.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <unistd.h>

#include "travexplorer/planning/tsplib.hpp"
#include "support/tsplib_data.hpp"

namespace travexplorer {
namespace {

TsplibProblem parse(const std::string& text) {
  std::istringstream in(text);
  return parse_tsplib(in, "test.atsp");
}

/// The InputError message of parsing `text` ("" if it parsed).
std::string error_of(const std::string& text) {
  try {
    (void)parse(text);
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

TEST(Tsplib, ReadsTheBundledAtspFilesAndIgnoresTheDiagonal) {
  const std::filesystem::path dir = testing::tsplib_dir();
  for (const char* name : {"br17", "ftv33", "ftv70", "kro124p"})
    ASSERT_TRUE(std::filesystem::is_regular_file(dir / (std::string(name) + ".atsp"))) << "missing " << name;
  const TsplibProblem br17 = read_tsplib((dir / "br17.atsp").string());
  EXPECT_EQ(br17.name, "br17");
  EXPECT_EQ(br17.type, "ATSP");
  ASSERT_EQ(br17.costs.size(), 17);
  EXPECT_EQ(br17.costs(0, 1), 3);  // first row: 9999 3 5 48 ...
  EXPECT_EQ(br17.costs(0, 3), 48);
  EXPECT_EQ(br17.costs(1, 0), 3);
  EXPECT_EQ(br17.costs(0, 16), 5);  // the row wraps onto the next line
  for (int i = 0; i < 17; ++i) EXPECT_EQ(br17.costs(i, i), 0);
  const std::pair<const char*, int> dims[] = {{"ftv33", 34}, {"ftv70", 71}, {"kro124p", 100}};
  for (const auto& [name, dim] : dims) {
    const TsplibProblem p = read_tsplib((dir / (std::string(name) + ".atsp")).string());
    EXPECT_EQ(p.costs.size(), dim) << name;
    for (int i = 0; i < dim; ++i) EXPECT_EQ(p.costs(i, i), 0) << name;
  }
}

TEST(Tsplib, ExplicitFormats) {
  const TsplibProblem full = parse(
      "NAME: t\nTYPE: ATSP\nDIMENSION: 3\nEDGE_WEIGHT_TYPE: EXPLICIT\n"
      "EDGE_WEIGHT_FORMAT: FULL_MATRIX\nEDGE_WEIGHT_SECTION\n99 1 2\n3 99 4\n5 6 99\nEOF\n");
  EXPECT_EQ(full.costs(0, 1), 1);
  EXPECT_EQ(full.costs(1, 0), 3);
  EXPECT_EQ(full.costs(2, 1), 6);
  EXPECT_EQ(full.costs(2, 2), 0);
  const TsplibProblem upper = parse(
      "TYPE : TSP\nDIMENSION : 3\nEDGE_WEIGHT_TYPE : EXPLICIT\nEDGE_WEIGHT_FORMAT : UPPER_ROW\n"
      "EDGE_WEIGHT_SECTION\n7 8\n9\n");
  EXPECT_EQ(upper.costs(0, 1), 7);
  EXPECT_EQ(upper.costs(1, 0), 7);
  EXPECT_EQ(upper.costs(0, 2), 8);
  EXPECT_EQ(upper.costs(2, 1), 9);
  const TsplibProblem lower = parse(
      "TYPE: TSP\nDIMENSION: 3\nEDGE_WEIGHT_TYPE: EXPLICIT\nEDGE_WEIGHT_FORMAT: LOWER_DIAG_ROW\n"
      "EDGE_WEIGHT_SECTION\n0\n7 0\n8 9 0\nEOF\n");
  EXPECT_EQ(lower.costs(1, 0), 7);
  EXPECT_EQ(lower.costs(0, 2), 8);
  EXPECT_EQ(lower.costs(1, 2), 9);
}

TEST(Tsplib, CoordinateWeightTypes) {
  const std::string coords = "NODE_COORD_SECTION\n1 0 0\n2 3 4\n3 1.2 0\nEOF\n";
  const TsplibProblem euc = parse("TYPE: TSP\nDIMENSION: 3\nEDGE_WEIGHT_TYPE: EUC_2D\n" + coords);
  EXPECT_EQ(euc.costs(0, 1), 5);
  EXPECT_EQ(euc.costs(0, 2), 1);  // nint(1.2)
  const TsplibProblem ceil2d = parse("TYPE: TSP\nDIMENSION: 3\nEDGE_WEIGHT_TYPE: CEIL_2D\n" + coords);
  EXPECT_EQ(ceil2d.costs(0, 2), 2);
  // ATT: r = sqrt(25/10) = 1.58 -> nint 2 (>= r, so 2).
  const TsplibProblem att = parse("TYPE: TSP\nDIMENSION: 3\nEDGE_WEIGHT_TYPE: ATT\n" + coords);
  EXPECT_EQ(att.costs(0, 1), 2);
  // GEO: burma14 nodes 1-3; TSPLIB's matrix has d(1,2) = 153, d(1,3) = 510.
  const TsplibProblem geo = parse(
      "TYPE: TSP\nDIMENSION: 3\nEDGE_WEIGHT_TYPE: GEO\nNODE_COORD_SECTION\n"
      "1 16.47 96.10\n2 16.47 94.44\n3 20.09 92.54\nEOF\n");
  EXPECT_EQ(geo.costs(0, 1), 153);
  EXPECT_EQ(geo.costs(0, 2), 510);
}

const std::string kHeader3 =
    "NAME: bad\nTYPE: ATSP\nDIMENSION: 3\nEDGE_WEIGHT_TYPE: EXPLICIT\n"
    "EDGE_WEIGHT_FORMAT: FULL_MATRIX\nEDGE_WEIGHT_SECTION\n";

TEST(TsplibErrors, ShortMatrixNamesTheLineAndTheCount) {
  const std::string msg = error_of(kHeader3 + "0 1 2\n3 0 4\n5 6\nEOF\n");
  EXPECT_NE(msg.find("test.atsp:10"), std::string::npos) << msg;  // the EOF line
  EXPECT_NE(msg.find("EDGE_WEIGHT_SECTION"), std::string::npos) << msg;
  EXPECT_NE(msg.find("expected 9 weights"), std::string::npos) << msg;
  EXPECT_NE(msg.find("found only 8"), std::string::npos) << msg;
  EXPECT_NE(error_of(kHeader3 + "0 1 2\n3 0 4\n").find("found only 6"), std::string::npos);
}

TEST(TsplibErrors, WrongDimensionTooSmall) {
  // DIMENSION 3 but a 4x4 matrix: the 10th number is unexpected (line 9).
  const std::string msg = error_of(kHeader3 + "0 1 2 3\n4 0 5 6\n7 8 0 9\n1 2 3 0\nEOF\n");
  EXPECT_NE(msg.find("test.atsp:9"), std::string::npos) << msg;
  EXPECT_NE(msg.find("DIMENSION 3"), std::string::npos) << msg;
}

TEST(TsplibErrors, NonNumericTokenNamesItsLine) {
  const std::string msg = error_of(kHeader3 + "0 1 2\n3 x 4\n5 6 0\nEOF\n");
  EXPECT_NE(msg.find("test.atsp:8"), std::string::npos) << msg;
  EXPECT_NE(msg.find("'x'"), std::string::npos) << msg;
}

TEST(TsplibErrors, UnknownEdgeWeightTypeAndOtherHeaderErrors) {
  std::string msg = error_of("TYPE: ATSP\nDIMENSION: 3\nEDGE_WEIGHT_TYPE: MAN_3D\n");
  EXPECT_NE(msg.find("test.atsp:3"), std::string::npos) << msg;
  EXPECT_NE(msg.find("EDGE_WEIGHT_TYPE"), std::string::npos) << msg;
  EXPECT_NE(msg.find("MAN_3D"), std::string::npos) << msg;
  msg = error_of("TYPE: ATSP\nDIMENSION: three\n");
  EXPECT_NE(msg.find("test.atsp:2: DIMENSION"), std::string::npos) << msg;
  msg = error_of("TYPE: CVRP\n");
  EXPECT_NE(msg.find("test.atsp:1: TYPE"), std::string::npos) << msg;
  msg = error_of(
      "TYPE: ATSP\nEDGE_WEIGHT_TYPE: EXPLICIT\nEDGE_WEIGHT_FORMAT: FULL_MATRIX\n"
      "EDGE_WEIGHT_SECTION\n0 1\n1 0\n");
  EXPECT_NE(msg.find("DIMENSION must be given"), std::string::npos) << msg;
  msg = error_of("TYPE: TSP\nDIMENSION: 2\nEDGE_WEIGHT_TYPE: EUC_2D\nNODE_COORD_SECTION\n1 0 0\n5 1 1\n");
  EXPECT_NE(msg.find("test.atsp:6"), std::string::npos) << msg;
  EXPECT_NE(msg.find("outside 1..2"), std::string::npos) << msg;
  msg = error_of("TYPE: TSP\nDIMENSION: 2\nEDGE_WEIGHT_TYPE: EXPLICIT\nEOF\n");
  EXPECT_NE(msg.find("EDGE_WEIGHT_SECTION"), std::string::npos) << msg;
}

TEST(TsplibErrors, MissingFileNamesTheFile) {
  try {
    (void)read_tsplib("/nonexistent/dir/x.atsp");
    FAIL() << "no exception";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/dir/x.atsp"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("cannot open"), std::string::npos);
  }
}

TEST(TsplibTour, WritesAtomicallyAndLeavesNothingOnFailure) {
  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() / ("travexplorer_tour_" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  const std::filesystem::path file = dir / "t.tour";
  write_tsplib_tour(file.string(), "t", std::vector<int>{0, 2, 1}, 42);
  std::ifstream in(file);
  std::stringstream text;
  text << in.rdbuf();
  EXPECT_EQ(text.str(),
            "NAME : t.tour\nCOMMENT : Length = 42\nTYPE : TOUR\nDIMENSION : 3\nTOUR_SECTION\n"
            "1\n3\n2\n-1\nEOF\n");
  // Overwrite: the old content is replaced, no temporary file remains.
  write_tsplib_tour(file.string(), "t", std::vector<int>{1, 0}, 7);
  int files = 0;
  for ([[maybe_unused]] const auto& entry : std::filesystem::directory_iterator(dir)) ++files;
  EXPECT_EQ(files, 1);
  EXPECT_THROW(write_tsplib_tour((dir / "missing_dir" / "x.tour").string(), "t", std::vector<int>{0}, 0), InputError);
  EXPECT_FALSE(std::filesystem::exists(dir / "missing_dir"));
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace travexplorer
