// to_string of every public enum outside the explorer module: each
// enumerator has its own name, none falls through to the fallback of an
// unhandled value ("?"; "unknown" for StairKind and FailureCategory, checked
// by distinctness). The explorer's enums are tested with the explorer.

#include <gtest/gtest.h>

#include <initializer_list>
#include <set>
#include <string>

#include "travexplorer/frontier/active_perception.hpp"
#include "travexplorer/frontier/frontier_manager.hpp"
#include "travexplorer/map/traversability_layer.hpp"
#include "travexplorer/map/voxel_map.hpp"
#include "travexplorer/planning/bspline_optimizer.hpp"
#include "travexplorer/planning/execute_review.hpp"
#include "travexplorer/planning/tour_planner.hpp"
#include "travexplorer/semantics/model_server_clients.hpp"
#include "travexplorer/sim/agent.hpp"
#include "travexplorer/sim/building_generator.hpp"
#include "travexplorer/sim/objectnav.hpp"

namespace travexplorer {
namespace {

/// Every enumerator's name is non-empty, not a fallback, and distinct.
template <typename Enum>
void expect_distinct_names(std::initializer_list<Enum> all) {
  std::set<std::string> seen;
  for (const Enum e : all) {
    const std::string name = to_string(e);
    EXPECT_FALSE(name.empty()) << "enumerator " << int(e);
    EXPECT_NE(name, "?") << "enumerator " << int(e);
    EXPECT_TRUE(seen.insert(name).second) << "two enumerators named " << name;
  }
  EXPECT_EQ(seen.size(), all.size());
}

TEST(ToString, Map) {
  expect_distinct_names({VoxelState::Unknown, VoxelState::Free, VoxelState::Occupied});
  expect_distinct_names({TraversabilityMode::Geometric, TraversabilityMode::Semantic, TraversabilityMode::Static});
}

TEST(ToString, Frontier) {
  expect_distinct_names({FrontierMode::Traversable, FrontierMode::Projected2D, FrontierMode::Unconstrained3D});
  expect_distinct_names({FrontierSource::Geometric, FrontierSource::Semantic});
  expect_distinct_names({CameraAction::None, CameraAction::LookDown, CameraAction::LookUp});
  expect_distinct_names({PerceptionReason::None, PerceptionReason::BlindSpot, PerceptionReason::VirtualGround,
                         PerceptionReason::Descending});
}

TEST(ToString, FrontierModeIsTheYamlSpelling) {
  EXPECT_STREQ(to_string(FrontierMode::Traversable), "traversable");
  EXPECT_STREQ(to_string(FrontierMode::Projected2D), "projected2d");
  EXPECT_STREQ(to_string(FrontierMode::Unconstrained3D), "unconstrained3d");
}

TEST(ToString, Planning) {
  expect_distinct_names({CandidateKind::TargetObject, CandidateKind::StairLandmark, CandidateKind::GeometricFrontier,
                         CandidateKind::SemanticFrontier});
  expect_distinct_names({ActiveSet::None, ActiveSet::TargetObjects, ActiveSet::Frontiers, ActiveSet::StairLandmarks});
  expect_distinct_names(
      {DiscreteAction::Stop, DiscreteAction::MoveForward, DiscreteAction::TurnLeft, DiscreteAction::TurnRight});
  expect_distinct_names({BSplineStatus::Ok, BSplineStatus::TooShort, BSplineStatus::Infeasible});
}

TEST(ToString, Semantics) {
  expect_distinct_names({BoxDetector::GroundingDino, BoxDetector::Yolov7});
  EXPECT_STREQ(to_string(BoxDetector::GroundingDino), "gdino");  // model_servers.detector in the Go2 YAML
  EXPECT_STREQ(to_string(BoxDetector::Yolov7), "yolov7");
}

TEST(ToString, Sim) {
  expect_distinct_names({sim::Action::kStop, sim::Action::kMoveForward, sim::Action::kTurnLeft, sim::Action::kTurnRight,
                         sim::Action::kLookUp, sim::Action::kLookDown});
  expect_distinct_names({sim::StairKind::kStraight, sim::StairKind::kLShaped, sim::StairKind::kUShaped});
  expect_distinct_names({sim::EpisodeEnd::kStopCalled, sim::EpisodeEnd::kStepLimit, sim::EpisodeEnd::kNoFrontier,
                         sim::EpisodeEnd::kStuck});
  expect_distinct_names({sim::FailureCategory::kNone, sim::FailureCategory::kFalsePositive,
                         sim::FailureCategory::kStepOut, sim::FailureCategory::kNoFrontier,
                         sim::FailureCategory::kStuck});
}

TEST(ToString, OutOfRangeValuesAreMarked) {
  EXPECT_STREQ(to_string(VoxelState(200)), "?");
  EXPECT_STREQ(to_string(CandidateKind(200)), "?");
  EXPECT_STREQ(to_string(sim::EpisodeEnd(200)), "?");
}

}  // namespace
}  // namespace travexplorer
