// travexplorer-go2 [--config data/configs/go2.yaml] [--target chair] [--output cmd_vel|dds]
//                  [--perception http|sim|none] [--dry-run] [--lockstep] [--report FILE] [ROS remappings]
// The Explorer on a Unitree Go2 through ROS 1 (docs/go2.md). Exit codes:
// 0 the explorer reported the target reached, 1 the mission ended otherwise,
// 2 bad configuration or input, 3 a stop requested by SIGINT / SIGTERM.
#include <csignal>
#include <cstdio>
#include <CLI/CLI.hpp>

#include "config.hpp"
#include "node.hpp"
#include "ros_port.hpp"

namespace {
void on_signal(int) { travexplorer::go2::Go2Node::request_shutdown(); }
}  // namespace

int main(int argc, char** argv) {
  using namespace travexplorer;
  using namespace travexplorer::go2;
  // ROS strips its remapping arguments (name:=value) first.
  ros_init(argc, argv, "travexplorer_go2");

  CLI::App app{"travexplorer-go2: the cross-floor object search on a Unitree Go2 (ROS 1 / DDS)"};
  std::string config_path, target, output, perception, report, explorer_config;
  bool dry_run = false, lockstep = false;
  int dds_domain = -1;
  app.add_option("--config", config_path, "go2 YAML (data/configs/go2.yaml layout); default: built-in defaults");
  app.add_option("--target", target, "Object category to find (overrides the config)");
  app.add_option("--output", output, "cmd_vel | dds (overrides the config)");
  app.add_option("--perception", perception, "http | sim (SIMULATION only) | none (overrides the config)");
  app.add_option("--explorer-config", explorer_config, "Explorer YAML (overrides the config)");
  app.add_option("--report", report, "Append the final report line here (overrides the config)");
  app.add_option("--dds-domain", dds_domain, "DDS domain id (overrides the config)");
  app.add_flag("--dry-run", dry_run, "Compute and publish everything except motion commands");
  app.add_flag("--lockstep", lockstep,
               "SIMULATION ONLY: step in lock-step with travexplorer-go2-simbridge --lockstep (overrides the config)");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 2;
  }
  try {
    Go2Config cfg = config_path.empty() ? Go2Config() : load_go2_config(config_path);
    if (!target.empty()) cfg.target = target;
    if (!output.empty()) cfg.output = parse_output_mode(output);
    if (!perception.empty()) cfg.perception = parse_perception_source(perception);
    if (!explorer_config.empty()) cfg.explorer_config = explorer_config;
    if (!report.empty()) cfg.report_path = report;
    if (dds_domain >= 0) cfg.dds_domain = dds_domain;
    if (dry_run) cfg.dry_run = true;
    if (lockstep) cfg.lockstep = true;
    if (Validation v = cfg.validate()) throw ConfigError(*v);

    std::signal(SIGINT, on_signal);
    std::signal(SIGTERM, on_signal);
    Go2Node node(cfg);
    const MissionResult r = node.run();
    if (r.stop_reason == "shutdown") return 3;
    return r.target_reached ? 0 : 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "travexplorer-go2: %s\n", e.what());
    return 2;
  }
}
