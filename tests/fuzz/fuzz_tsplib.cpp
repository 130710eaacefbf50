// libFuzzer target: TSPLIB reader (parse_tsplib), every EDGE_WEIGHT_TYPE and
// format it supports. A parsed problem must be square with a zero diagonal;
// small ones are also solved, so an accepted file never breaks the solver.
#include <sstream>
#include <string>

#include "travexplorer/planning/atsp.hpp"
#include "travexplorer/planning/tsplib.hpp"
#include "fuzz_common.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace travexplorer;
  fuzz::expect_clean([&] {
    std::istringstream in(std::string(reinterpret_cast<const char*>(data), size));
    const TsplibProblem p = parse_tsplib(in, "fuzz.atsp");
    const int n = p.costs.size();
    TRAVEXPLORER_FUZZ_CHECK(n >= 1);
    TRAVEXPLORER_FUZZ_CHECK(p.type == "ATSP" || p.type == "TSP");
    for (int i = 0; i < n; ++i) TRAVEXPLORER_FUZZ_CHECK(p.costs(i, i) == 0);
    if (n <= 12) {
      AtspConfig config;
      config.time_limit_s = 0.05;
      config.runs = 1;
      AtspSolver solver(config);
      const AtspResult r = solver.solve(p.costs);
      TRAVEXPLORER_FUZZ_CHECK(int(r.tour.size()) == n);
    }
  });
  return 0;
}
