#pragma once
/// What every loop that drives the Explorer in the simulator needs: the
/// explorer's action as the agent's action, the scene's instances as the
/// SIMULATED perception backends' instance table, and the check that the
/// explorer's body is the simulated robot's.

#include <string>
#include <vector>

#include "travexplorer/core/internal/validation_text.hpp"

#include "travexplorer/explorer/explorer.hpp"
#include "travexplorer/semantics/simulated_perception.hpp"
#include "travexplorer/sim/agent.hpp"
#include "travexplorer/sim/scene.hpp"

namespace travexplorer::sim {

/// The agent action of an explorer action (same Habitat action set).
[[nodiscard]] inline Action to_sim_action(ExplorerAction action) {
  switch (action) {
    case ExplorerAction::Stop: return Action::kStop;
    case ExplorerAction::MoveForward: return Action::kMoveForward;
    case ExplorerAction::TurnLeft: return Action::kTurnLeft;
    case ExplorerAction::TurnRight: return Action::kTurnRight;
    case ExplorerAction::LookUp: return Action::kLookUp;
    case ExplorerAction::LookDown: return Action::kLookDown;
  }
  return Action::kStop;
}

/// Id, category and room type of every scene instance, for SimulatedSegmenter
/// and SimulatedImageTextScorer.
[[nodiscard]] inline std::vector<SimInstance> sim_instances(const Scene& scene) {
  std::vector<SimInstance> out;
  out.reserve(scene.instances().size());
  for (const Instance& inst : scene.instances()) {
    SimInstance s;
    s.id = inst.id;
    s.category = inst.category;
    if (inst.room_id >= 0 && size_t(inst.room_id) < scene.rooms().size()) s.room_type = scene.room(inst.room_id).type;
    out.push_back(std::move(s));
  }
  return out;
}

/// The explorer's body (ExplorerConfig::robot) must be the simulated robot's
/// (the agent the episodes were generated for): names the first field, of
/// those the agent simulates, in which they differ.
[[nodiscard]] inline Validation body_mismatch(const RobotBody& explorer, const RobotBody& agent) {
  const std::pair<const char*, double RobotBody::*> simulated[] = {{"radius_m", &RobotBody::radius_m},
                                                                   {"height_m", &RobotBody::height_m},
                                                                   {"max_climb_m", &RobotBody::max_climb_m},
                                                                   {"max_slope_deg", &RobotBody::max_slope_deg},
                                                                   {"camera_height_m", &RobotBody::camera_height_m}};
  for (const auto& [name, member] : simulated)
    if (explorer.*member != agent.*member)
      return ConfigIssue{std::string("robot.") + name,
                         "is " + internal::format_number(explorer.*member) + " but the simulated agent's is " +
                             internal::format_number(agent.*member) + " (the body the episodes were generated for)"};
  return std::nullopt;
}

}  // namespace travexplorer::sim
