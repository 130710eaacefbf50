#pragma once
/// The two conversions every loop that drives the Explorer in the simulator
/// needs: the explorer's action as the agent's action, and the scene's
/// instances as the SIMULATED perception backends' instance table.

#include <vector>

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

}  // namespace travexplorer::sim
