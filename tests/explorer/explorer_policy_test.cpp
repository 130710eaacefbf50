// The explorer's behaviour rules (explorer_policy.hpp, candidate_pool.hpp),
// rule by rule on scripted inputs. Each test fails when its rule is removed.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "travexplorer/explorer/candidate_pool.hpp"
#include "travexplorer/explorer/explorer.hpp"
#include "travexplorer/explorer/explorer_policy.hpp"

namespace travexplorer {
namespace {

TEST(LookAround, LooksDownTurnsAFullCircleAndLooksUpThenRenewsTurnsOnly) {
  LookAround look;
  EXPECT_FALSE(look.active());
  look.start(12, true);
  std::vector<ExplorerAction> seen;
  while (look.active()) seen.push_back(look.next());
  ASSERT_EQ(seen.size(), 14u);
  EXPECT_EQ(seen.front(), ExplorerAction::LookDown);
  EXPECT_EQ(seen.back(), ExplorerAction::LookUp);
  for (size_t i = 1; i + 1 < seen.size(); ++i) EXPECT_EQ(seen[i], ExplorerAction::TurnLeft);
  look.start_turns(3);
  int turns = 0;
  while (look.active()) turns += look.next() == ExplorerAction::TurnLeft;
  EXPECT_EQ(turns, 3);
  look.start(12, false);
  EXPECT_EQ(look.next(), ExplorerAction::TurnLeft);
  look.abandon();
  EXPECT_FALSE(look.active());
}

TEST(GoalCommitment, ANewGoalMustBeCheaperByTheMargin) {
  EXPECT_TRUE(keep_current_goal(5000, 4500, 1.0));  // 0.5 m cheaper: keep
  EXPECT_TRUE(keep_current_goal(5000, 4001, 1.0));
  EXPECT_FALSE(keep_current_goal(5000, 3999, 1.0));  // more than 1 m cheaper: switch
  EXPECT_FALSE(keep_current_goal(5000, 4999, 0.0));  // no margin: any cheaper goal wins
}

TEST(PursuitBudget, AFrontierPursuedLongerThanItsBudgetIsGivenUp) {
  ExplorerPolicyConfig c;  // 40 steps + 8 per metre
  PursuitBudget budget(c);
  ASSERT_TRUE(budget.enabled());
  const Vec3 place(1, 2, 0);
  int charges = 0;
  while (!budget.charge(7, place, [] { return 2.0; })) ++charges;
  EXPECT_EQ(charges, 40 + 16);  // the budget is set from the first path (2 m) ...
  PursuitBudget later(c);
  int n = 0;
  double length = 2.0;
  while (!later.charge(7, place, [&] { return length; })) ++n, length = 100.0;
  EXPECT_EQ(n, 56) << "... and is not re-evaluated as the path changes";
  c.frontier_pursuit_base_steps = 0;
  EXPECT_FALSE(PursuitBudget(c).enabled());
}

TEST(PursuitBudget, AFrontierRecreatedAtThePlaceKeepsItsSpentSteps) {
  ExplorerPolicyConfig c;
  PursuitBudget by_place(c);
  for (int i = 0; i < 30; ++i) ASSERT_FALSE(by_place.charge(1, Vec3(0, 0, 0), [] { return 0.0; }));
  // A mode switch re-creates the frontier 0.5 m away under id 2: it inherits
  // the 30 spent steps of its 40-step budget.
  for (int i = 0; i < 10; ++i) ASSERT_FALSE(by_place.charge(2, Vec3(0.5, 0, 0), [] { return 0.0; }));
  EXPECT_TRUE(by_place.charge(2, Vec3(0.5, 0, 0), [] { return 0.0; }));
  // Another storey (0.6 m up) or 1 m away is another pursuit.
  EXPECT_FALSE(by_place.charge(3, Vec3(0.5, 0, 0.7), [] { return 0.0; }));
  EXPECT_FALSE(by_place.charge(4, Vec3(1.6, 0, 0), [] { return 0.0; }));
  c.frontier_pursuit_by_place = false;
  PursuitBudget by_id(c);
  for (int i = 0; i < 40; ++i) by_id.charge(1, Vec3(0, 0, 0), [] { return 0.0; });
  EXPECT_FALSE(by_id.charge(2, Vec3(0.5, 0, 0), [] { return 0.0; }));
}

TEST(StairTransition, EndsOnANewFloorOrAfterItsStepLimit) {
  ExplorerPolicyConfig c;  // 2 m, 250 steps
  StairTransition t(c);
  EXPECT_FALSE(t.tick(0.0)) << "inactive";
  t.start(0.1, 7);
  EXPECT_TRUE(t.active());
  EXPECT_EQ(t.stair(), 7);
  EXPECT_DOUBLE_EQ(t.z0_m(), 0.1);
  EXPECT_FALSE(t.tick(1.0));
  EXPECT_FALSE(t.tick(2.1)) << "2.0 m above the start, not more";
  EXPECT_TRUE(t.tick(2.2));
  EXPECT_FALSE(t.active());
  t.start(0.0, 3);
  int steps = 0;
  while (!t.tick(0.5)) ++steps;
  EXPECT_EQ(steps, 250);
  t.start(0.0, 3);
  t.abort();
  EXPECT_FALSE(t.active());
}

TEST(ProgressWatchdog, StuckOnlyWithAFullWindowWithoutProgress) {
  ExplorerPolicyConfig c;  // 0.25 m progress, 0.5 m spread
  ProgressWatchdog still(c, 5);
  for (int i = 0; i < 4; ++i) still.record(Vec3(0.01 * i, 0, 0));
  EXPECT_FALSE(still.stuck()) << "window not full";
  still.record(Vec3(0.04, 0, 0));
  EXPECT_TRUE(still.stuck());
  ProgressWatchdog moving(c, 5);
  for (int i = 0; i < 10; ++i) moving.record(Vec3(0.1 * i, 0, 0));
  EXPECT_FALSE(moving.stuck());
  // Out 0.6 m and back: little net progress, but it went somewhere.
  ProgressWatchdog round_trip(c, 5);
  for (double x : {0.0, 0.3, 0.6, 0.3, 0.0}) round_trip.record(Vec3(x, 0, 0));
  EXPECT_FALSE(round_trip.stuck());
}

StopTarget target_at(const Vec3& centre, double horizontal_m, double z_min, double z_max) {
  StopTarget t;
  t.centre_world = centre;
  t.horizontal_m = horizontal_m;
  t.z_min_m = z_min;
  t.z_max_m = z_max;
  return t;
}

TEST(StopTest, StopsOnlyAtAVisibleTargetInReachOnTheStorey) {
  const ExplorerPolicyConfig c;  // 0.85 m, rise 0.3, drop 1.6
  const Vec3 robot(0, 0, 0);
  int attempts = 0;
  int asked = 0;
  auto visible = [&](int n) {
    return [&asked, n](size_t) {
      ++asked;
      return n;
    };
  };
  std::vector<StopTarget> t{target_at(Vec3(0.6, 0, 0.5), 0.5, 0.2, 0.8)};
  EXPECT_EQ(stop_test(t, robot, 0.0, 0.0, 10, attempts, c, visible(10)).kind, StopDecision::Kind::Stop);
  // Too far: nothing is asked of the camera.
  asked = 0;
  t[0].horizontal_m = 0.9;
  EXPECT_EQ(stop_test(t, robot, 0.0, 0.0, 10, attempts, c, visible(10)).kind, StopDecision::Kind::None);
  EXPECT_EQ(asked, 0);
  // Another storey: above (bottom over feet + 1.6 m) or below (top under feet - 0.3 m).
  t[0] = target_at(Vec3(0.6, 0, 2.5), 0.5, 1.7, 2.6);
  EXPECT_EQ(stop_test(t, robot, 0.0, 0.0, 10, attempts, c, visible(10)).kind, StopDecision::Kind::None);
  t[0] = target_at(Vec3(0.6, 0, -1.0), 0.5, -1.5, -0.4);
  EXPECT_EQ(stop_test(t, robot, 0.0, 0.0, 10, attempts, c, visible(10)).kind, StopDecision::Kind::None);
  EXPECT_EQ(attempts, 0);
}

TEST(StopTest, ATargetInReachButNotInViewIsFacedThenGivenUp) {
  const ExplorerPolicyConfig c;  // 16 attempts, 0.3 rad, 0.1 rad
  const Vec3 robot(0, 0, 0);
  auto none = [](size_t) { return 0; };
  std::vector<StopTarget> t{target_at(Vec3(0, 0.6, 0.5), 0.5, 0.2, 0.8)};  // to the left
  int attempts = 0;
  StopDecision d = stop_test(t, robot, 0.0, 0.0, 10, attempts, c, none);
  EXPECT_EQ(d.kind, StopDecision::Kind::Align);
  EXPECT_EQ(d.action, ExplorerAction::TurnLeft);
  EXPECT_EQ(stop_test(t, robot, M_PI, 0.0, 10, attempts, c, none).action, ExplorerAction::TurnRight);
  // Facing it (0.2 rad off): level the camera, then a turn for a new view.
  EXPECT_EQ(stop_test(t, robot, M_PI / 2 - 0.2, 0.5, 10, attempts, c, none).action, ExplorerAction::LookUp);
  EXPECT_EQ(stop_test(t, robot, M_PI / 2, -0.5, 10, attempts, c, none).action, ExplorerAction::LookDown);
  EXPECT_EQ(stop_test(t, robot, M_PI / 2, 0.0, 10, attempts, c, none).action, ExplorerAction::TurnLeft);
  EXPECT_EQ(attempts, 5);
  while (attempts < 16) ASSERT_EQ(stop_test(t, robot, 0.0, 0.0, 10, attempts, c, none).kind, StopDecision::Kind::Align);
  d = stop_test(t, robot, 0.0, 0.0, 10, attempts, c, none);
  EXPECT_EQ(d.kind, StopDecision::Kind::GiveUp);
  EXPECT_EQ(d.target, 0u);
  // Given up: not aligned to again, but it still stops the robot in view.
  t[0].given_up = true;
  attempts = 0;
  EXPECT_EQ(stop_test(t, robot, 0.0, 0.0, 10, attempts, c, none).kind, StopDecision::Kind::None);
  EXPECT_EQ(stop_test(t, robot, 0.0, 0.0, 10, attempts, c, [](size_t) { return 10; }).kind, StopDecision::Kind::Stop);
}

std::vector<RankedFrontier> frontiers(std::initializer_list<std::pair<double, double>> cost_z) {
  std::vector<RankedFrontier> f;
  uint32_t id = 1;
  for (const auto& [cost, z] : cost_z) f.push_back({cost, z, id, size_t(id - 1)}), ++id;
  return f;
}

std::vector<uint32_t> ids(const std::vector<RankedFrontier>& f) {
  std::vector<uint32_t> out;
  for (const RankedFrontier& r : f) out.push_back(r.id);
  return out;
}

TEST(CandidatePoolRules, OffStoreyFrontiersWaitWhileOneOnTheStoreyIsReachable) {
  const CandidatePoolConfig c;  // band 0.6 m
  // Ids 1..3: on the storey far, up the stairs near, on the storey near.
  auto f = frontiers({{9000, 0.1}, {1000, 2.9}, {4000, -0.2}});
  filter_frontiers(f, 0.0, TransitionView{}, c);
  EXPECT_EQ(ids(f), (std::vector<uint32_t>{3, 1}));
  // The storey exhausted: the off-storey frontiers lead on.
  auto off = frontiers({{3000, 2.9}, {1000, -2.9}});
  filter_frontiers(off, 0.0, TransitionView{}, c);
  EXPECT_EQ(ids(off), (std::vector<uint32_t>{2, 1}));
  // No band: no storey rule.
  CandidatePoolConfig none = c;
  none.floor_first_band_m = 0.0;
  auto all = frontiers({{9000, 0.1}, {1000, 2.9}});
  filter_frontiers(all, 0.0, TransitionView{}, none);
  EXPECT_EQ(ids(all), (std::vector<uint32_t>{2, 1}));
}

TEST(CandidatePoolRules, DuringATransitionOnlyFrontiersOffTheOldFloorCount) {
  const CandidatePoolConfig c;  // 0.3 m
  const TransitionView t{true, 0.0, 5};
  // On the stair (robot at 1.4 m): the old floor's frontiers (z 0.1, 0.2) drop,
  // the storey rule does not apply (the upper floor's 2.9 m frontier stays).
  auto f = frontiers({{1000, 0.1}, {2000, 0.2}, {8000, 2.9}, {5000, 1.3}});
  filter_frontiers(f, 1.4, t, c);
  EXPECT_EQ(ids(f), (std::vector<uint32_t>{4, 3}));
  // None off the old floor: all stay.
  auto old = frontiers({{1000, 0.1}, {2000, 0.2}});
  filter_frontiers(old, 0.0, t, c);
  EXPECT_EQ(ids(old), (std::vector<uint32_t>{1, 2}));
}

TEST(CandidatePoolRules, AtMostTheFrontierLimitNearestFirstTiesById) {
  CandidatePoolConfig c;
  c.frontier_limit = 2;
  auto f = frontiers({{3000, 0}, {1000, 0}, {1000, 0}, {500, 0}});
  filter_frontiers(f, 0.0, TransitionView{}, c);
  EXPECT_EQ(ids(f), (std::vector<uint32_t>{4, 2}));
}

TEST(CandidatePoolRules, AGivenUpTargetIsRetriedAfterItsWait) {
  CandidatePool pool(CandidatePoolConfig{}, CandidatePoolMethod{});  // 100 steps
  EXPECT_FALSE(pool.target_blocked(3, 10));
  pool.fail_target(3, 10);
  pool.fail_target(3, 50);  // a second failure keeps the first step
  EXPECT_TRUE(pool.target_ever_failed(3));
  EXPECT_TRUE(pool.target_blocked(3, 109));
  EXPECT_FALSE(pool.target_blocked(3, 110));
  EXPECT_FALSE(pool.target_ever_failed(3)) << "the retry forgets the failure";
  EXPECT_FALSE(pool.target_blocked(4, 10));
}

TEST(CandidatePoolRules, AFailedStairCountsAsTwoUses) {
  CandidatePool pool(CandidatePoolConfig{}, CandidatePoolMethod{});
  EXPECT_EQ(pool.stair_uses_of(1), 0);
  pool.add_stair_use(1);
  pool.fail_stair(2);
  EXPECT_EQ(pool.stair_uses_of(1), 1);
  EXPECT_EQ(pool.stair_uses_of(2), 2);
}

TEST(CandidatePoolRules, KeysAreUniqueAcrossTheSets) {
  EXPECT_EQ(candidate_key(CandidateKind::GeometricFrontier, 5), 5u);
  EXPECT_EQ(candidate_key(CandidateKind::SemanticFrontier, 5), 5u);  // one frontier id space
  EXPECT_NE(candidate_key(CandidateKind::TargetObject, 5), candidate_key(CandidateKind::StairLandmark, 5));
  EXPECT_NE(candidate_key(CandidateKind::TargetObject, 5), 5u);
}

template <typename Enum>
void expect_distinct_names(std::initializer_list<Enum> all) {
  std::vector<std::string> seen;
  for (const Enum e : all) {
    const std::string name = to_string(e);
    EXPECT_NE(name, "?") << int(e);
    EXPECT_EQ(std::count(seen.begin(), seen.end(), name), 0) << name;
    seen.push_back(name);
  }
}

TEST(ExplorerEnums, EveryEnumeratorHasItsOwnName) {
  using A = ExplorerAction;
  expect_distinct_names({A::Stop, A::MoveForward, A::TurnLeft, A::TurnRight, A::LookUp, A::LookDown});
  using P = ExplorerPhase;
  expect_distinct_names({P::LookAround, P::Explore, P::Approach, P::Done, P::StairTransition});
  using R = ExplorerStopReason;
  expect_distinct_names({R::None, R::TargetReached, R::NoFrontier, R::Stuck});
  using G = GoalKind;
  expect_distinct_names({G::None, G::Target, G::Stair, G::Frontier, G::SemanticFrontier});
  using I = ControlIntent;
  expect_distinct_names({I::Hold, I::FollowPath, I::TurnLeft, I::TurnRight, I::LookUp, I::LookDown});
  expect_distinct_names({ExplorerControlMode::Discrete, ExplorerControlMode::Continuous});
}

TEST(ExplorerPolicyConfig, DefaultsAreValidAndBadValuesNameTheField) {
  EXPECT_FALSE(ExplorerPolicyConfig{}.validate().has_value());
  EXPECT_FALSE(CandidatePoolConfig{}.validate().has_value());
  ExplorerPolicyConfig c;
  c.stuck_spread_m = 0.1;
  ASSERT_TRUE(c.validate().has_value());
  EXPECT_EQ(c.validate()->field, "Explorer.stuck_spread_m");
  CandidatePoolConfig p;
  p.transition_band_m = -1;
  ASSERT_TRUE(p.validate().has_value());
  EXPECT_EQ(p.validate()->field, "Explorer.transition_band_m");
}

}  // namespace
}  // namespace travexplorer
