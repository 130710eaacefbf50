// Regressions of the YAML config reader on hostile files (issue 10): keys that
// are not scalars must be an InputError naming the file and line, not a
// yaml-cpp conversion exception that the apps would report as a runtime
// failure (exit 1 instead of 2).
#include <gtest/gtest.h>

#include <string>

#include "travexplorer/explorer/explorer.hpp"

using namespace travexplorer;

namespace {

std::string input_error(const std::string& yaml) {
  try {
    (void)parse_explorer_config(yaml, "hostile.yaml");
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

TEST(ExplorerConfigRegression, NonScalarKeysAreInputErrorsNamingFileAndLine) {
  for (const std::string& yaml :
       {std::string("? [map, esdf]\n: {resolution_m: 0.05}\n"), std::string("map:\n  ? {a: 1}\n  : 0.05\n"),
        std::string("tour:\n  atsp:\n    ? [seed]\n    : 3\n"), std::string("~: {resolution_m: 0.05}\n")}) {
    SCOPED_TRACE(yaml);
    const std::string msg = input_error(yaml);
    EXPECT_NE(msg.find("hostile.yaml:"), std::string::npos) << msg;
    EXPECT_NE(msg.find("expected a plain key"), std::string::npos) << msg;
  }
  // The field path is named where the key sits inside a section.
  EXPECT_NE(input_error("map:\n  ? [x]\n  : 1\n").find("hostile.yaml:2: map: expected a plain key"), std::string::npos)
      << input_error("map:\n  ? [x]\n  : 1\n");
}

// Found by tests/cli (travexplorer-sim --config DIR ran with the defaults):
// a directory opens as an empty stream, so it must be rejected by name.
TEST(ExplorerConfigRegression, ADirectoryIsAnInputErrorNotAnEmptyConfig) {
  const std::string dir = ::testing::TempDir();
  try {
    (void)load_explorer_config(dir);
    ADD_FAILURE() << "a directory was read as a config";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("is a directory"), std::string::npos) << e.what();
  }
}

TEST(ExplorerConfigRegression, PlainKeysStillParse) {
  const ExplorerConfig c = parse_explorer_config("map:\n  resolution_m: 0.1\ntour:\n  atsp:\n    seed: 3\n", "ok.yaml");
  EXPECT_DOUBLE_EQ(c.map.resolution_m, 0.1);
  EXPECT_EQ(c.tour.atsp.seed, 3u);
}

}  // namespace
