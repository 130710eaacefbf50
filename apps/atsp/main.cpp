// travexplorer-atsp FILE [--time-limit S] [--seed N] [--runs R] [--trials T]
//                        [--target L] [--tour-out FILE] [--json]
// Solves a TSPLIB ATSP/TSP instance; bad input: one message on stderr, exit 2;
// a runtime failure (e.g. out of memory): one message, exit 1.
#include <cstdio>
#include <iostream>
#include <optional>
#include <string>
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "travexplorer/planning/atsp.hpp"
#include "travexplorer/planning/tsplib.hpp"

int main(int argc, char** argv) {
  using namespace travexplorer;
  CLI::App app{"Solve a TSPLIB ATSP/TSP instance with travexplorer's LKH-style solver"};
  std::string file, tour_out;
  AtspConfig config;
  bool json = false;
  std::optional<int64_t> target;
  app.add_option("file", file, "TSPLIB file (.atsp/.tsp)")->required();
  app.add_option("--time-limit", config.time_limit_s, "wall-time budget in seconds")->capture_default_str();
  app.add_option("--seed", config.seed, "random seed")->capture_default_str();
  app.add_option("--runs", config.runs, "independent restarts")->capture_default_str();
  app.add_option("--trials", config.max_trials, "kicks per run (0 = 10 n)")->capture_default_str();
  app.add_option("--ascent-iterations", config.ascent_max_iterations,
                 "subgradient iterations of the Held-Karp ascent (0 = auto)")
      ->capture_default_str();
  app.add_option("--target", target, "stop once a tour this short is found (e.g. a known optimum)");
  app.add_option("--tour-out", tour_out, "write the tour as a TSPLIB TOUR file (atomically)");
  app.add_flag("--json", json, "print one JSON object");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    if (e.get_exit_code() == 0) return app.exit(e);          // --help
    std::cerr << "travexplorer-atsp: " << e.what() << "\n";  // one line, exit 2
    return 2;
  }
  if (target) config.target_length = *target;
  try {
    if (Validation issue = config.validate()) {
      std::cerr << "travexplorer-atsp: " << issue->what() << "\n";
      return 2;
    }
    const TsplibProblem problem = read_tsplib(file);
    AtspSolver solver(config);
    const AtspResult result = solver.solve(problem.costs);
    if (!tour_out.empty()) write_tsplib_tour(tour_out, problem.name, result.tour, result.length);
    if (json) {
      nlohmann::json out;
      out["name"] = problem.name;
      out["dimension"] = problem.costs.size();
      out["length"] = result.length;
      out["time_s"] = result.time_s;
      out["tour"] = result.tour;
      if (result.lower_bound) out["lower_bound"] = *result.lower_bound;
      out["proven_optimal"] = result.proven_optimal;
      out["exact"] = result.exact;
      out["ascent_time_s"] = result.ascent_time_s;
      out["trials"] = result.trials;
      out["runs"] = result.runs;
      out["seed"] = config.seed;
      std::cout << out.dump() << "\n";
    } else {
      std::printf("name: %s\nlength: %lld\ntime_s: %.6f\n", problem.name.c_str(), static_cast<long long>(result.length),
                  result.time_s);
      if (result.lower_bound)
        std::printf("lower_bound: %lld%s\n", static_cast<long long>(*result.lower_bound),
                    result.proven_optimal ? " (tour proven optimal)" : "");
    }
  } catch (const InputError& e) {
    std::cerr << "travexplorer-atsp: " << e.what() << "\n";
    return 2;
  } catch (const ConfigError& e) {
    std::cerr << "travexplorer-atsp: " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {  // e.g. std::bad_alloc: a runtime failure, not a crash
    std::cerr << "travexplorer-atsp: runtime failure: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
