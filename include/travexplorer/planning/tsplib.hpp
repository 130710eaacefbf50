#pragma once
/// TSPLIB95 reader (TYPE ATSP/TSP) and TOUR writer for the ATSP solver and
/// its CLI. Supported: EDGE_WEIGHT_TYPE EXPLICIT (FULL_MATRIX, UPPER_ROW,
/// LOWER_ROW, UPPER_DIAG_ROW, LOWER_DIAG_ROW and the *_COL forms), EUC_2D,
/// CEIL_2D, ATT and GEO with NODE_COORD_SECTION. The diagonal is ignored (set
/// to 0): TSPLIB files store placeholders such as 9999 or 100000000 there.

#include <cstdint>
#include <iosfwd>
#include <span>
#include <string>

#include "travexplorer/planning/atsp.hpp"

namespace travexplorer {

/// One parsed TSPLIB problem.
struct TsplibProblem {
  std::string name;     ///< NAME (empty if absent)
  std::string type;     ///< "ATSP" or "TSP"
  std::string comment;  ///< COMMENT lines joined by "; "
  CostMatrix costs;     ///< DIMENSION x DIMENSION, diagonal 0
};

/// Reads a TSPLIB file. Throws InputError "file:line: FIELD: what was
/// expected" on a missing file, wrong DIMENSION, short or long matrix, unknown
/// TYPE/EDGE_WEIGHT_TYPE/EDGE_WEIGHT_FORMAT or a non-numeric token.
[[nodiscard]] TsplibProblem read_tsplib(const std::string& path);

/// Parses TSPLIB text from a stream; `source` names it in error messages.
[[nodiscard]] TsplibProblem parse_tsplib(std::istream& in, const std::string& source);

/// Writes a TSPLIB TOUR file (1-based node ids, -1, EOF) atomically: the text
/// goes to a temporary file in the same directory that is renamed over
/// `path`, so a failure never leaves a partial file. Throws InputError when
/// the file cannot be written.
void write_tsplib_tour(const std::string& path, const std::string& name, std::span<const int> tour, int64_t length);

}  // namespace travexplorer
