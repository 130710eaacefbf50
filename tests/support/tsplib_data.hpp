#pragma once
/// The TSPLIB instances bundled with the tests (tests/data/tsplib, see its
/// README.md) and their proven optima. TRAVEXPLORER_TSPLIB_DIR is set by the
/// test-support target.

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

namespace travexplorer::testing {

/// Directory of the bundled .atsp files and optima.csv.
inline std::filesystem::path tsplib_dir() { return TRAVEXPLORER_TSPLIB_DIR; }

/// One row of optima.csv.
struct TsplibOptimum {
  std::string name;  ///< file stem, e.g. "br17" for br17.atsp
  int dimension = 0;
  int64_t optimal_tour_length = 0;
};

/// Every instance of optima.csv, in file order. Throws std::runtime_error when
/// the file is missing or a row does not parse, so a test using it fails.
inline std::vector<TsplibOptimum> tsplib_optima() {
  const std::filesystem::path path = tsplib_dir() / "optima.csv";
  std::ifstream in(path);
  if (!in) throw std::runtime_error("missing " + path.string());
  std::vector<TsplibOptimum> rows;
  std::string line;
  std::getline(in, line);  // header: name,dimension,optimal_tour_length
  for (int line_no = 2; std::getline(in, line); ++line_no) {
    if (line.empty()) continue;
    std::istringstream fields(line);
    TsplibOptimum row;
    std::string dimension, length;
    if (!std::getline(fields, row.name, ',') || !std::getline(fields, dimension, ',') || !std::getline(fields, length))
      throw std::runtime_error(path.string() + ":" + std::to_string(line_no) + ": expected name,dimension,length");
    row.dimension = std::stoi(dimension);
    row.optimal_tour_length = std::stoll(length);
    rows.push_back(row);
  }
  return rows;
}

}  // namespace travexplorer::testing
