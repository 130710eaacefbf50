// The explorer's behaviour rules (explorer_policy.hpp, candidate_pool.hpp),
// rule by rule on scripted inputs; ExplorerPolicy on a scripted PolicyWorld.
// Each test fails when its rule is removed.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <optional>
#include <string>
#include <utility>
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

/// A scripted PolicyWorld: its answers are fields, its effects are recorded
/// in order, and every query is counted.
struct ScriptedWorld final : PolicyWorld {
  bool review_drops_goal = false;
  StopVerdict verdict;
  DiscreteAction action = DiscreteAction::MoveForward;
  double path_m = 0.0;
  std::vector<std::pair<uint64_t, int64_t>> front_mm;  ///< J_front by candidate id (else 0)

  int reviews = 0, stop_tests = 0, next_actions = 0;
  mutable int path_lengths = 0;
  std::vector<int> align_attempts_seen;  ///< the counter as each stop test received it
  std::vector<std::string> effects;

  bool review_goal(const VoxelIndex&) override {
    ++reviews;
    return review_drops_goal;
  }
  int64_t front_cost_mm(const Candidate& c) const override {
    for (const auto& [id, mm] : front_mm)
      if (id == c.id) return mm;
    return 0;
  }
  StopVerdict stop_test(int& align_attempts) override {
    ++stop_tests;
    align_attempts_seen.push_back(align_attempts);
    if (verdict.kind == StopDecision::Kind::Align) ++align_attempts;
    return verdict;
  }
  DiscreteAction next_action() override {
    ++next_actions;
    return action;
  }
  double path_length_m() const override {
    ++path_lengths;
    return path_m;
  }
  void frontier_dormant(uint32_t frontier) override {
    effects.push_back("frontier_dormant " + std::to_string(frontier));
  }
  void target_failed(int cluster, int step) override {
    effects.push_back("target_failed " + std::to_string(cluster) + " at " + std::to_string(step));
  }
  void stair_failed(int cluster) override { effects.push_back("stair_failed " + std::to_string(cluster)); }
  void stair_used(int cluster) override { effects.push_back("stair_used " + std::to_string(cluster)); }
};

/// The defaults without the initial look-around.
ExplorerPolicyConfig without_look_around() {
  ExplorerPolicyConfig c;
  c.look_around_turns = 0;
  c.look_around_down = false;
  return c;
}

PolicyGoal goal_at(CandidateKind kind, uint32_t source, const Vec3& voxel_centre) {
  PolicyGoal g;
  g.id = candidate_key(kind, source);
  g.kind = kind;
  g.source = source;
  g.voxel_centre_world = voxel_centre;
  g.goal_world = voxel_centre + Vec3(0, 0, 0.025);
  return g;
}

PolicyInput at(const Vec3& robot, std::optional<PolicyGoal> goal = std::nullopt) {
  PolicyInput in;
  in.robot_world = robot;
  in.goal = std::move(goal);
  return in;
}

/// An ExplorerPolicy stepped on a ScriptedWorld, one begin_step and decide per step.
struct ScriptedPolicy {
  explicit ScriptedPolicy(const ExplorerPolicyConfig& c) : policy(c, PolicyActionSpace::discrete(c, 0.5)) {}
  PolicyDecision step(const PolicyInput& in) {
    policy.begin_step(++steps, in.robot_world, world);
    return policy.decide(in, world);
  }
  ExplorerPolicy policy;
  ScriptedWorld world;
  int steps = 0;
};

const Vec3 kOrigin(0, 0, 0);
const PolicyGoal kFrontier = goal_at(CandidateKind::GeometricFrontier, 3, Vec3(2, 0, 0));
const PolicyGoal kTarget = goal_at(CandidateKind::TargetObject, 9, Vec3(2, 0, 0));
const PolicyGoal kStair = goal_at(CandidateKind::StairLandmark, 5, Vec3(2, 0, 0));

TEST(ExplorerPolicy, LooksAroundFirstAndAbandonsItForAReliableTargetGoalAfterLevellingTheCamera) {
  ScriptedPolicy s{ExplorerPolicyConfig{}};  // look down, 12 turns, look up
  EXPECT_EQ(s.policy.phase(), ExplorerPhase::LookAround);
  PolicyDecision d = s.step(at(kOrigin, kFrontier));
  EXPECT_EQ(d.action, ExplorerAction::LookDown);
  EXPECT_EQ(d.phase, ExplorerPhase::LookAround);
  // A reliable target in the pool while a frontier is the goal: the turn goes on.
  PolicyInput in = at(kOrigin, kFrontier);
  in.reliable_target = true;
  in.camera_pitch_down_rad = 0.5;
  d = s.step(in);
  EXPECT_EQ(d.action, ExplorerAction::TurnLeft);
  EXPECT_EQ(d.phase, ExplorerPhase::LookAround);
  // The target is the goal: the camera is levelled, then the path is followed.
  in.goal = kTarget;
  d = s.step(in);
  EXPECT_EQ(d.action, ExplorerAction::LookUp);
  EXPECT_EQ(d.phase, ExplorerPhase::Approach);
  in.camera_pitch_down_rad = 0.0;
  d = s.step(in);
  EXPECT_EQ(d.action, ExplorerAction::MoveForward);
  EXPECT_TRUE(d.follow_path);
  EXPECT_EQ(s.world.next_actions, 1) << "no path is followed during the look-around";
}

TEST(ExplorerPolicy, RenewsATurnOnlyLookAroundWhenCandidatesRunOutThenStopsWithNoFrontier) {
  ExplorerPolicyConfig c;  // 3 steps without a candidate, 1 renewal
  c.look_around_turns = 2;
  c.look_around_down = false;
  ScriptedPolicy s{c};
  std::vector<std::pair<ExplorerAction, ExplorerPhase>> seen;
  for (int i = 0; i < 12 && s.policy.phase() != ExplorerPhase::Done; ++i) {
    const PolicyDecision d = s.step(at(kOrigin));
    seen.emplace_back(d.action, d.phase);
  }
  using A = ExplorerAction;
  using P = ExplorerPhase;
  const std::vector<std::pair<A, P>> expected{
      {A::TurnLeft, P::LookAround}, {A::TurnLeft, P::LookAround},  // the initial look-around
      {A::TurnLeft, P::Explore},    {A::TurnLeft, P::Explore},     // no candidate ...
      {A::TurnLeft, P::Explore},                                   // ... for 3 steps: renewed
      {A::TurnLeft, P::LookAround}, {A::TurnLeft, P::LookAround},  // turns only
      {A::TurnLeft, P::Explore},    {A::TurnLeft, P::Explore},    {A::Stop, P::Done}};
  EXPECT_EQ(seen, expected);
  const PolicyDecision again = s.step(at(kOrigin, kFrontier));
  EXPECT_EQ(again.stop_reason, ExplorerStopReason::NoFrontier) << "Done is final";
  // Without a candidate and a pitched camera, the camera is levelled first.
  ScriptedPolicy pitched{without_look_around()};
  PolicyInput in = at(kOrigin);
  in.camera_pitch_down_rad = 0.5;
  EXPECT_EQ(pitched.step(in).action, ExplorerAction::LookUp);
}

TEST(ExplorerPolicy, OnlyConsecutiveStepsWithoutACandidateCount) {
  ExplorerPolicyConfig c;  // 3 steps
  c.look_around_turns = 2;
  c.look_around_down = false;
  ScriptedPolicy s{c};
  for (int i = 0; i < 2; ++i) ASSERT_EQ(s.step(at(kOrigin, kFrontier)).phase, ExplorerPhase::LookAround);
  s.step(at(kOrigin));
  s.step(at(kOrigin));
  s.step(at(kOrigin, kFrontier));  // a goal restarts the count
  s.step(at(kOrigin));
  s.step(at(kOrigin));
  EXPECT_EQ(s.step(at(kOrigin, kFrontier)).phase, ExplorerPhase::Explore) << "no renewed look-around yet";
  s.step(at(kOrigin));
  s.step(at(kOrigin));
  s.step(at(kOrigin));
  EXPECT_EQ(s.step(at(kOrigin, kFrontier)).phase, ExplorerPhase::LookAround);
}

TEST(ExplorerPolicy, NoCandidateDuringAStairTransitionAbortsItAndFailsTheStair) {
  ScriptedPolicy s{without_look_around()};
  s.world.action = DiscreteAction::Stop;
  s.step(at(kOrigin, kStair));  // arrival: the transition starts
  ASSERT_TRUE(s.policy.transition_view().active);
  for (int i = 0; i < 3; ++i) EXPECT_EQ(s.step(at(Vec3(0, 0, 0.5))).phase, ExplorerPhase::StairTransition);
  EXPECT_FALSE(s.policy.transition_view().active);
  EXPECT_EQ(s.world.effects, (std::vector<std::string>{"stair_failed 5"}));
  EXPECT_EQ(s.step(at(Vec3(0, 0, 0.5))).phase, ExplorerPhase::Explore);
}

TEST(ExplorerPolicy, ArrivingAtAStairStartsATransitionThatANewFloorEndsWithTheStairUsed) {
  ScriptedPolicy s{without_look_around()};  // a 2 m floor change
  s.world.action = DiscreteAction::Stop;
  EXPECT_EQ(s.step(at(Vec3(0, 0, 0.1), kStair)).phase, ExplorerPhase::Explore);
  const TransitionView t = s.policy.transition_view();
  EXPECT_TRUE(t.active);
  EXPECT_DOUBLE_EQ(t.z0_m, 0.1);
  EXPECT_EQ(t.stair, 5);
  s.world.action = DiscreteAction::MoveForward;
  EXPECT_EQ(s.step(at(Vec3(1, 0, 1.2), kFrontier)).phase, ExplorerPhase::StairTransition);
  EXPECT_EQ(s.step(at(Vec3(2, 0, 1.9), kFrontier)).phase, ExplorerPhase::StairTransition);
  EXPECT_TRUE(s.world.effects.empty());
  EXPECT_EQ(s.step(at(Vec3(3, 0, 2.2), kFrontier)).phase, ExplorerPhase::Explore);
  EXPECT_FALSE(s.policy.transition_view().active);
  EXPECT_EQ(s.world.effects, (std::vector<std::string>{"stair_used 5"}));
  // A stair reached during a transition counts as used, and starts none.
  ScriptedPolicy during{without_look_around()};
  during.world.action = DiscreteAction::Stop;
  during.step(at(kOrigin, kStair));
  during.step(at(Vec3(0, 0, 0.5), goal_at(CandidateKind::StairLandmark, 6, Vec3(1, 0, 0.5))));
  EXPECT_EQ(during.world.effects, (std::vector<std::string>{"stair_used 6"}));
  EXPECT_EQ(during.policy.transition_view().stair, 5);
}

TEST(ExplorerPolicy, AFrontierReachedButNotClearedGoesDormantAndTheRobotFacesIt) {
  ScriptedPolicy s{without_look_around()};
  s.world.action = DiscreteAction::Stop;
  const PolicyDecision d = s.step(at(kOrigin, goal_at(CandidateKind::SemanticFrontier, 3, Vec3(0, -1, 0))));
  EXPECT_EQ(s.world.effects, (std::vector<std::string>{"frontier_dormant 3"}));
  EXPECT_EQ(d.action, ExplorerAction::TurnRight) << "the goal is to the right";
  EXPECT_FALSE(d.follow_path);
  EXPECT_FALSE(s.policy.goal().has_value());
}

TEST(ExplorerPolicy, ATargetReachedThatFailsTheStopTestIsGivenUp) {
  ScriptedPolicy s{without_look_around()};
  s.world.action = DiscreteAction::Stop;
  PolicyInput in = at(kOrigin, kTarget);
  in.reliable_target = true;
  const PolicyDecision d = s.step(in);
  EXPECT_EQ(s.world.stop_tests, 1);
  EXPECT_EQ(d.phase, ExplorerPhase::Approach);
  EXPECT_EQ(s.world.effects, (std::vector<std::string>{"target_failed 9 at 1"}));
  EXPECT_FALSE(s.policy.goal().has_value());
}

TEST(ExplorerPolicy, TheStopTestStopsAlignsOrGivesUpAndIsAskedOnlyWithAReliableTarget) {
  ScriptedPolicy none{without_look_around()};
  none.world.verdict.kind = StopDecision::Kind::Stop;
  EXPECT_EQ(none.step(at(kOrigin, kFrontier)).action, ExplorerAction::MoveForward);
  EXPECT_EQ(none.world.stop_tests, 0);

  PolicyInput in = at(kOrigin, kTarget);
  in.reliable_target = true;
  ScriptedPolicy stop{without_look_around()};
  stop.world.verdict.kind = StopDecision::Kind::Stop;
  PolicyDecision d = stop.step(in);
  EXPECT_EQ(d.action, ExplorerAction::Stop);
  EXPECT_EQ(d.phase, ExplorerPhase::Done);
  EXPECT_EQ(d.stop_reason, ExplorerStopReason::TargetReached);
  EXPECT_EQ(stop.world.next_actions, 0);

  ScriptedPolicy align{without_look_around()};
  align.world.verdict = {StopDecision::Kind::Align, ExplorerAction::TurnRight, -1};
  d = align.step(in);
  EXPECT_EQ(d.action, ExplorerAction::TurnRight);
  EXPECT_EQ(d.phase, ExplorerPhase::Approach);
  EXPECT_FALSE(d.follow_path);
  EXPECT_EQ(align.world.next_actions, 0);

  ScriptedPolicy give_up{without_look_around()};
  give_up.world.verdict = {StopDecision::Kind::GiveUp, ExplorerAction::Stop, 4};
  d = give_up.step(in);
  EXPECT_EQ(give_up.world.effects, (std::vector<std::string>{"target_failed 4 at 1"}));
  EXPECT_EQ(d.action, ExplorerAction::MoveForward) << "then it goes on";
}

TEST(ExplorerPolicy, AlignmentStepsAreCountedPerGoal) {
  ScriptedPolicy s{without_look_around()};
  s.world.verdict = {StopDecision::Kind::Align, ExplorerAction::TurnLeft, -1};
  PolicyInput in = at(kOrigin, kTarget);
  in.reliable_target = true;
  s.step(in);
  s.step(in);
  in.goal = goal_at(CandidateKind::TargetObject, 10, Vec3(1, 1, 0));
  s.step(in);
  EXPECT_EQ(s.world.align_attempts_seen, (std::vector<int>{0, 1, 0}));
}

TEST(ExplorerPolicy, NoProgressStopsWithStuckButTheLookAroundDoesNotCount) {
  ExplorerPolicyConfig c;  // a 14-step look-around
  c.max_stuck_steps = 5;
  ScriptedPolicy s{c};
  PolicyDecision d;
  while (d.phase != ExplorerPhase::Done && s.steps < 40) d = s.step(at(kOrigin, kFrontier));
  EXPECT_EQ(d.stop_reason, ExplorerStopReason::Stuck);
  EXPECT_EQ(s.steps, 14 + 5) << "five steps on the spot after the look-around";
}

TEST(ExplorerPolicy, ACameraMoveWithinTheCooldownIsIgnored) {
  ScriptedPolicy s{without_look_around()};  // 6 steps, look-down pitch 0.5 rad
  PolicyInput in = at(kOrigin, kFrontier);
  in.camera = CameraAction::LookDown;
  std::vector<ExplorerAction> seen;
  for (int i = 0; i < 7; ++i) seen.push_back(s.step(in).action);
  using A = ExplorerAction;
  EXPECT_EQ(seen, (std::vector<A>{A::LookDown, A::MoveForward, A::MoveForward, A::MoveForward, A::MoveForward,
                                  A::MoveForward, A::LookDown}));
  // Already looking down (within the tolerance), or asked up while level: nothing to do.
  ScriptedPolicy down{without_look_around()};
  in.camera_pitch_down_rad = 0.45;
  EXPECT_EQ(down.step(in).action, ExplorerAction::MoveForward);
  in.camera = CameraAction::LookUp;
  in.camera_pitch_down_rad = 0.0;
  EXPECT_EQ(down.step(in).action, ExplorerAction::MoveForward);
  in.camera_pitch_down_rad = 0.45;
  EXPECT_EQ(down.step(in).action, ExplorerAction::LookUp);
}

TEST(ExplorerPolicy, AFrontierPursuedOverItsBudgetGoesDormant) {
  ExplorerPolicyConfig c = without_look_around();
  c.frontier_pursuit_base_steps = 4;
  c.frontier_pursuit_steps_per_m = 1.0;
  ScriptedPolicy s{c};
  s.world.path_m = 2.0;  // a budget of 4 + 2 steps
  for (int i = 0; i < 6; ++i) ASSERT_EQ(s.step(at(kOrigin, kFrontier)).action, ExplorerAction::MoveForward);
  EXPECT_TRUE(s.world.effects.empty());
  EXPECT_TRUE(s.policy.goal().has_value());
  EXPECT_EQ(s.step(at(kOrigin, kFrontier)).action, ExplorerAction::MoveForward);
  EXPECT_EQ(s.world.effects, (std::vector<std::string>{"frontier_dormant 3"}));
  EXPECT_FALSE(s.policy.goal().has_value());
  EXPECT_EQ(s.world.path_lengths, 1) << "the path length is asked when the pursuit starts only";
  // Targets have no budget.
  ScriptedPolicy target{c};
  for (int i = 0; i < 10; ++i) target.step(at(kOrigin, kTarget));
  EXPECT_TRUE(target.world.effects.empty());
}

Candidate candidate(CandidateKind kind, uint32_t source) {
  Candidate c;
  c.kind = kind;
  c.source = source;
  c.id = candidate_key(kind, source);
  return c;
}

TEST(ExplorerPolicy, HoldsItsGoalForTheReplanPeriodUnlessATargetAppearsOrItLeavesThePool) {
  ScriptedPolicy s{without_look_around()};  // re-solved every 3 steps
  const std::vector<Candidate> pool{candidate(CandidateKind::GeometricFrontier, 1),
                                    candidate(CandidateKind::GeometricFrontier, 3)};  // 3: the goal
  std::vector<std::optional<size_t>> held;
  for (int i = 0; i < 4; ++i) {
    s.policy.begin_step(++s.steps, kOrigin, s.world);
    held.push_back(s.policy.hold_goal(pool));
    s.policy.decide(at(kOrigin, kFrontier), s.world);
  }
  EXPECT_EQ(held, (std::vector<std::optional<size_t>>{std::nullopt, 1, 1, std::nullopt}));
  // A target appears in the pool: re-solve at once.
  std::vector<Candidate> with_target = pool;
  with_target.push_back(candidate(CandidateKind::TargetObject, 9));
  s.policy.begin_step(++s.steps, kOrigin, s.world);
  EXPECT_FALSE(s.policy.hold_goal(with_target).has_value());
  s.policy.decide(at(kOrigin, kFrontier), s.world);
  // The goal left the pool: re-solve.
  s.policy.begin_step(++s.steps, kOrigin, s.world);
  EXPECT_FALSE(s.policy.hold_goal(std::vector<Candidate>{pool[0]}).has_value());
}

TEST(ExplorerPolicy, KeepsTheCurrentGoalAfterAReSolveUnlessTheNewOneIsCheaperByTheMargin) {
  ScriptedPolicy s{without_look_around()};  // 1 m margin
  s.step(at(kOrigin, kFrontier));           // the goal: frontier 3
  const std::vector<Candidate> pool{candidate(CandidateKind::GeometricFrontier, 3),
                                    candidate(CandidateKind::GeometricFrontier, 4)};
  TourPlan plan;
  plan.order = {1, 0};
  plan.robot_cost_mm = {4500, 5000};
  EXPECT_EQ(s.policy.commit_goal(pool, plan, 1, s.world), std::optional<size_t>(0)) << "0.5 m cheaper: kept";
  plan.robot_cost_mm = {3900, 5000};
  EXPECT_EQ(s.policy.commit_goal(pool, plan, 1, s.world), std::optional<size_t>(1)) << "1.1 m cheaper: switched";
  s.world.front_mm = {{pool[1].id, 200}};  // J_front counts
  EXPECT_EQ(s.policy.commit_goal(pool, plan, 1, s.world), std::optional<size_t>(0));
  plan.robot_cost_mm = {4500, kInfiniteCostMm};
  EXPECT_EQ(s.policy.commit_goal(pool, plan, 1, s.world), std::optional<size_t>(1)) << "the current one is unreachable";
}

TEST(ExplorerPolicy, RequestsStairModeNearAStairGoalAndDuringATransition) {
  ScriptedPolicy s{without_look_around()};  // 2.5 m
  EXPECT_FALSE(s.policy.requests_stair_mode(kOrigin));
  s.step(at(kOrigin, kStair));  // goal_world (2, 0, 0.025)
  EXPECT_TRUE(s.policy.requests_stair_mode(Vec3(-0.4, 0, 0)));
  EXPECT_FALSE(s.policy.requests_stair_mode(Vec3(-0.6, 0, 0)));
  s.step(at(kOrigin, kFrontier));
  EXPECT_FALSE(s.policy.requests_stair_mode(Vec3(2, 0, 0))) << "a frontier goal";
  s.world.action = DiscreteAction::Stop;
  s.step(at(kOrigin, kStair));  // reached: the transition starts and the goal is done
  s.world.action = DiscreteAction::MoveForward;
  s.step(at(kOrigin, kFrontier));
  EXPECT_TRUE(s.policy.requests_stair_mode(Vec3(50, 0, 0)));
}

TEST(ExplorerPolicy, AGoalTheReviewDropsAfterAForwardMoveHasItsEffect) {
  const std::vector<std::pair<PolicyGoal, std::string>> cases{
      {kFrontier, "frontier_dormant 3"}, {kTarget, "target_failed 9 at 2"}, {kStair, "stair_failed 5"}};
  for (const auto& [goal, effect] : cases) {
    ScriptedPolicy s{without_look_around()};
    s.world.review_drops_goal = true;
    s.step(at(kOrigin, goal));
    EXPECT_EQ(s.world.reviews, 0) << "nothing moved forward yet";
    s.policy.begin_step(++s.steps, kOrigin, s.world);
    EXPECT_EQ(s.world.reviews, 1);
    EXPECT_EQ(s.world.effects, (std::vector<std::string>{effect}));
    EXPECT_FALSE(s.policy.goal().has_value());
  }
  // After a turn there is nothing to review.
  ScriptedPolicy turned{without_look_around()};
  turned.world.action = DiscreteAction::TurnLeft;
  turned.step(at(kOrigin, kFrontier));
  turned.step(at(kOrigin, kFrontier));
  EXPECT_EQ(turned.world.reviews, 0);
}

}  // namespace
}  // namespace travexplorer
