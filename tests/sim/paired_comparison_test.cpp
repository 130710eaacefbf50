// Paired statistics of two runs against hand-computed values: Wilson
// intervals, McNemar's exact p, Student's t critical values, the paired SPL
// interval, the splits and the refusal of runs over different episodes.
#include <gtest/gtest.h>

#include <cmath>
#include <set>
#include <string>
#include <vector>

#include "travexplorer/core/error.hpp"
#include "travexplorer/sim/paired_comparison.hpp"

using namespace travexplorer;
using namespace travexplorer::sim;

namespace {

EpisodeOutcome outcome(const std::string& id, bool success, double spl, int start_floor = 0, int goal_floor = 0) {
  EpisodeOutcome o;
  o.episode_id = id;
  o.scene_id = "gen-0001/gen-0001.glb";
  o.object_category = "chair";
  o.geodesic_distance_m = 4.5;
  o.start_floor = start_floor;
  o.goal_floor = goal_floor;
  o.cross_floor = start_floor != goal_floor;
  o.direction = goal_floor > start_floor ? "up" : goal_floor < start_floor ? "down" : "none";
  o.success = success;
  o.spl = spl;
  return o;
}

PairedEpisode pair(bool success_a, bool success_b, double spl_a = 0, double spl_b = 0) {
  PairedEpisode p;
  p.success_a = success_a;
  p.success_b = success_b;
  p.spl_a = spl_a;
  p.spl_b = spl_b;
  return p;
}

std::vector<const PairedEpisode*> pointers(const std::vector<PairedEpisode>& episodes) {
  std::vector<const PairedEpisode*> out;
  for (const PairedEpisode& e : episodes) out.push_back(&e);
  return out;
}

/// The error message of `f`, or "" when it does not throw InputError.
template <typename F>
std::string input_error_of(F f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.what();
  }
  return {};
}

}  // namespace

TEST(PairedComparison, WilsonIntervalMatchesHandComputedValues) {
  // (p + z²/2n ± z sqrt(p(1-p)/n + z²/4n²)) / (1 + z²/n), z = 1.96, by hand.
  auto ci = wilson_interval(18, 24);
  ASSERT_TRUE(ci);
  EXPECT_NEAR(ci->lower, 0.551006, 1e-6);
  EXPECT_NEAR(ci->upper, 0.880006, 1e-6);
  ci = wilson_interval(50, 100);
  ASSERT_TRUE(ci);
  EXPECT_NEAR(ci->lower, 0.403832, 1e-6);
  EXPECT_NEAR(ci->upper, 0.596168, 1e-6);
  ci = wilson_interval(3, 7);
  ASSERT_TRUE(ci);
  EXPECT_NEAR(ci->lower, 0.158220, 1e-6);
  EXPECT_NEAR(ci->upper, 0.749542, 1e-6);
  // No success: the lower bound is exactly 0; all successes: the upper one exactly 1.
  ci = wilson_interval(0, 10);
  ASSERT_TRUE(ci);
  EXPECT_EQ(ci->lower, 0.0);
  EXPECT_NEAR(ci->upper, 0.277533, 1e-6);
  ci = wilson_interval(10, 10);
  ASSERT_TRUE(ci);
  EXPECT_NEAR(ci->lower, 0.722467, 1e-6);
  EXPECT_EQ(ci->upper, 1.0);
  ci = wilson_interval(1, 1);
  ASSERT_TRUE(ci);
  EXPECT_NEAR(ci->lower, 0.206549, 1e-6);
  EXPECT_EQ(ci->upper, 1.0);
  // n = 0: no proportion, no interval.
  EXPECT_FALSE(wilson_interval(0, 0));
  // A wider level gives a wider interval.
  const auto ci99 = wilson_interval(18, 24, 2.5758293035489);
  EXPECT_LT(ci99->lower, 0.551006);
  EXPECT_GT(ci99->upper, 0.880006);
}

TEST(PairedComparison, McNemarExactPMatchesHandComputedValues) {
  // b = 10, c = 2: 2 (C(12,0) + C(12,1) + C(12,2)) / 2^12 = 2 * 79 / 4096.
  EXPECT_NEAR(mcnemar_exact_p(10, 2), 158.0 / 4096.0, 1e-12);
  EXPECT_NEAR(mcnemar_exact_p(10, 2), 0.0386, 5e-5);
  EXPECT_DOUBLE_EQ(mcnemar_exact_p(10, 2), mcnemar_exact_p(2, 10));  // two-sided: symmetric
  EXPECT_NEAR(mcnemar_exact_p(4, 2), 0.6875, 1e-12);                 // 2 * 22 / 64
  EXPECT_NEAR(mcnemar_exact_p(0, 6), 0.03125, 1e-12);                // 2 / 64
  EXPECT_NEAR(mcnemar_exact_p(30, 12), 0.007915897334896727, 1e-12);
  // b = c: the tail is over one half, p = 1; b + c = 0: p = 1; one discordant pair: p = 1.
  EXPECT_EQ(mcnemar_exact_p(5, 5), 1.0);
  EXPECT_EQ(mcnemar_exact_p(0, 0), 1.0);
  EXPECT_EQ(mcnemar_exact_p(1, 0), 1.0);
  // Large n: 2^-1350 underflows a double, the log-space sum does not.
  EXPECT_NEAR(mcnemar_exact_p(700, 650), 0.18231034946700564, 1e-9);
}

TEST(PairedComparison, StudentTCriticalValuesMatchTables) {
  EXPECT_NEAR(student_t_critical(0.95, 1), 12.7062047, 1e-6);
  EXPECT_NEAR(student_t_critical(0.95, 2), 4.3026527, 1e-6);
  EXPECT_NEAR(student_t_critical(0.95, 3), 3.1824463, 1e-6);
  EXPECT_NEAR(student_t_critical(0.95, 10), 2.2281389, 1e-6);
  EXPECT_NEAR(student_t_critical(0.95, 23), 2.0686576, 1e-6);
  EXPECT_NEAR(student_t_critical(0.95, 30), 2.0422725, 1e-6);
  EXPECT_NEAR(student_t_critical(0.95, 120), 1.9799304, 1e-6);
  // Towards the normal quantile for many degrees of freedom.
  EXPECT_NEAR(student_t_critical(0.95, 100000), kZ95, 1e-4);
}

TEST(PairedComparison, SplitCountsDiscordantPairsAndThePairedSplInterval) {
  // 3 both succeed, 2 A only, 1 B only, 2 neither.
  const std::vector<PairedEpisode> eps{
      pair(true, true, 0.8, 0.6), pair(true, true, 0.5, 0.5), pair(true, true, 0.9, 0.7), pair(true, false, 0.4, 0),
      pair(true, false, 0.6, 0),  pair(false, true, 0, 0.3),  pair(false, false),         pair(false, false)};
  const PairedSplit s = paired_split("all", pointers(eps));
  EXPECT_EQ(s.name, "all");
  EXPECT_EQ(s.episodes, 8u);
  EXPECT_EQ(s.successes_a, 5u);
  EXPECT_EQ(s.successes_b, 4u);
  EXPECT_EQ(s.b, 2u);
  EXPECT_EQ(s.c, 1u);
  EXPECT_EQ(s.mcnemar_p, 1.0);
  EXPECT_DOUBLE_EQ(*s.success_rate_a, 5.0 / 8.0);
  EXPECT_DOUBLE_EQ(*s.success_rate_b, 0.5);
  EXPECT_NEAR(s.success_rate_a_ci95->lower, wilson_interval(5, 8)->lower, 1e-15);
  EXPECT_NEAR(s.success_rate_b_ci95->upper, wilson_interval(4, 8)->upper, 1e-15);
  EXPECT_NEAR(*s.spl_a, 3.2 / 8.0, 1e-12);
  EXPECT_NEAR(*s.spl_b, 2.1 / 8.0, 1e-12);
  // d = (0.2, 0, 0.2, 0.4, 0.6, -0.3, 0, 0): mean 0.1375, sum of squared
  // deviations 0.69 - 8 * 0.1375² = 0.53875, s.e. sqrt(0.53875 / 7 / 8), t_{0.975,7} = 2.3646243.
  const double se = std::sqrt(0.53875 / 7.0 / 8.0);
  EXPECT_NEAR(*s.spl_difference, 0.1375, 1e-12);
  ASSERT_TRUE(s.spl_difference_ci95);
  EXPECT_NEAR(s.spl_difference_ci95->lower, 0.1375 - 2.3646243 * se, 1e-6);
  EXPECT_NEAR(s.spl_difference_ci95->upper, 0.1375 + 2.3646243 * se, 1e-6);
}

TEST(PairedComparison, EmptyAndOneEpisodeSplitsHaveNoIntervals) {
  const PairedSplit empty = paired_split("cross_down", {});
  EXPECT_EQ(empty.episodes, 0u);
  EXPECT_EQ(empty.mcnemar_p, 1.0);
  EXPECT_FALSE(empty.success_rate_a);
  EXPECT_FALSE(empty.success_rate_a_ci95);
  EXPECT_FALSE(empty.success_rate_b_ci95);
  EXPECT_FALSE(empty.spl_difference);
  EXPECT_FALSE(empty.spl_difference_ci95);
  const std::vector<PairedEpisode> one{pair(true, false, 0.7, 0)};
  const PairedSplit single = paired_split("all", pointers(one));
  EXPECT_EQ(single.b, 1u);
  EXPECT_EQ(single.mcnemar_p, 1.0);
  EXPECT_NEAR(*single.spl_difference, 0.7, 1e-15);
  EXPECT_FALSE(single.spl_difference_ci95);  // no spread from one pair
  EXPECT_TRUE(single.success_rate_a_ci95);
}

TEST(PairedComparison, SplitsByFloorAndOtherFloorsOnly) {
  // 0, 1 single-floor; 2, 3 up; 4 down. Episode 3's category is also on its start floor.
  const std::vector<EpisodeOutcome> a{outcome("0", true, 0.9), outcome("1", false, 0), outcome("2", true, 0.5, 0, 1),
                                      outcome("3", true, 0.6, 0, 1), outcome("4", false, 0, 1, 0)};
  std::vector<EpisodeOutcome> b = a;
  b[0].success = false;
  b[0].spl = 0;
  b[4].success = true;
  b[4].spl = 0.4;
  const std::set<std::string> start_floor_instance{"1", "3"};
  const PairedComparison pc = paired_comparison(pair_episodes(a, "A", b, "B", &start_floor_instance));
  std::vector<std::string> names;
  for (const PairedSplit& s : pc.splits) names.push_back(s.name);
  EXPECT_EQ(names,
            (std::vector<std::string>{"all", "single", "cross", "cross_up", "cross_down", "cross_other_floors_only"}));
  EXPECT_EQ(pc.split("all")->episodes, 5u);
  EXPECT_EQ(pc.split("all")->b, 1u);
  EXPECT_EQ(pc.split("all")->c, 1u);
  EXPECT_EQ(pc.split("single")->episodes, 2u);
  EXPECT_EQ(pc.split("single")->b, 1u);
  EXPECT_EQ(pc.split("cross")->episodes, 3u);
  EXPECT_EQ(pc.split("cross")->c, 1u);
  EXPECT_EQ(pc.split("cross_up")->episodes, 2u);
  EXPECT_EQ(pc.split("cross_up")->b + pc.split("cross_up")->c, 0u);
  EXPECT_EQ(pc.split("cross_down")->episodes, 1u);
  EXPECT_EQ(pc.split("cross_other_floors_only")->episodes, 2u);  // 2 and 4
  EXPECT_EQ(pc.split("cross_other_floors_only")->successes_a, 1u);
  EXPECT_EQ(pc.split("cross_other_floors_only")->successes_b, 2u);
  EXPECT_EQ(pc.split("nonsense"), nullptr);
  // Without the episode facts there is no other-floors-only split.
  const PairedComparison plain = paired_comparison(pair_episodes(a, "A", b, "B"));
  EXPECT_EQ(plain.splits.size(), 5u);
  EXPECT_EQ(plain.split("cross_other_floors_only"), nullptr);
}

TEST(PairedComparison, RunsOverDifferentEpisodesAreRefusedNamingTheEpisode) {
  const std::vector<EpisodeOutcome> a{outcome("0", true, 0.9), outcome("1", false, 0), outcome("2", true, 0.5, 0, 1)};
  // B lacks episode 1.
  std::vector<EpisodeOutcome> b{a[0], a[2]};
  std::string msg = input_error_of([&] { (void)pair_episodes(a, "runA/results.jsonl", b, "runB/results.jsonl"); });
  EXPECT_NE(msg.find("runA/results.jsonl"), std::string::npos) << msg;
  EXPECT_NE(msg.find("runB/results.jsonl"), std::string::npos) << msg;
  EXPECT_NE(msg.find("episode 1 is in only runA/results.jsonl"), std::string::npos) << msg;
  // B has an extra episode 7.
  b = a;
  b.push_back(outcome("7", true, 0.2));
  msg = input_error_of([&] { (void)pair_episodes(a, "runA", b, "runB"); });
  EXPECT_NE(msg.find("episode 7 is in only runB"), std::string::npos) << msg;
  // Same ids, another definition: category, geodesic, floors.
  b = a;
  b[1].object_category = "bed";
  msg = input_error_of([&] { (void)pair_episodes(a, "runA", b, "runB"); });
  EXPECT_NE(msg.find("episode 1 differs: object_category \"chair\" vs \"bed\""), std::string::npos) << msg;
  b = a;
  b[2].geodesic_distance_m = 4.6;
  msg = input_error_of([&] { (void)pair_episodes(a, "runA", b, "runB"); });
  EXPECT_NE(msg.find("episode 2 differs: geodesic_distance"), std::string::npos) << msg;
  b = a;
  b[2].goal_floor = 2;
  msg = input_error_of([&] { (void)pair_episodes(a, "runA", b, "runB"); });
  EXPECT_NE(msg.find("episode 2 differs: goal_floor 1 vs 2"), std::string::npos) << msg;
  // An episode twice in one run.
  b = a;
  b.push_back(a[0]);
  msg = input_error_of([&] { (void)pair_episodes(a, "runA", b, "runB"); });
  EXPECT_NE(msg.find("runB: episode 0 appears twice"), std::string::npos) << msg;
  // The same episodes in another order pair fine (outcomes may differ).
  b = {a[2], a[0], a[1]};
  b[0].success = false;
  const std::vector<PairedEpisode> p = pair_episodes(a, "runA", b, "runB");
  ASSERT_EQ(p.size(), 3u);
  EXPECT_EQ(p[2].episode_id, "2");
  EXPECT_TRUE(p[2].success_a);
  EXPECT_FALSE(p[2].success_b);
}
