// The candidate pool of Sec. V-A and its memory: see candidate_pool.hpp for
// the rules and docs/explorer.md for the choices the paper leaves open.

#include "travexplorer/explorer/candidate_pool.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace travexplorer {

namespace {

/// Early stop of the frontier ranking search. The ranking keeps the `limit`
/// nearest reachable frontiers of the preferred class (on the robot's storey,
/// or off the floor a transition started from) when any is reachable, else
/// the `limit` nearest of the others. Targets settle in order of J_geo, so
/// the search may stop once `limit` preferred ones are settled, or every
/// preferred one is, or (with none preferred) `limit` of the others: the kept
/// set is the one the full search gives.
class NearestFrontiersStop final : public SearchStop {
 public:
  /// by_node: (goal node, preferred) per frontier, sorted by node.
  NearestFrontiersStop(std::span<const std::pair<int32_t, bool>> by_node, size_t limit)
      : by_node_(by_node), limit_(limit) {
    for (const auto& e : by_node_) preferred_total_ += e.second ? 1 : 0;
  }
  void settled(int32_t node, uint32_t /*cost_mm*/) override {
    auto it = std::lower_bound(by_node_.begin(), by_node_.end(), std::pair<int32_t, bool>(node, false));
    for (; it != by_node_.end() && it->first == node; ++it) ++(it->second ? preferred_found_ : others_found_);
  }
  [[nodiscard]] bool done() const override {
    if (preferred_found_ >= limit_) return true;
    if (preferred_total_ > 0) return preferred_found_ == preferred_total_;
    return others_found_ >= limit_;
  }

 private:
  std::span<const std::pair<int32_t, bool>> by_node_;
  size_t limit_;
  size_t preferred_total_ = 0, preferred_found_ = 0, others_found_ = 0;
};

bool off_storey(double z_m, double robot_z_m, double band_m) { return std::abs(z_m - robot_z_m) > band_m; }

/// During a transition: off the floor it started from.
bool off_transition_floor(double z_m, const TransitionView& t, const CandidatePoolConfig& c) {
  return std::abs(z_m - t.z0_m) > c.transition_band_m;
}

/// The storey rule applies outside a transition, with a band.
bool storey_rule(const TransitionView& t, const CandidatePoolConfig& c) {
  return !t.active && c.floor_first_band_m > 0;
}

/// Whether the ranking prefers this frontier (NearestFrontiersStop's class).
bool preferred(double z_m, double robot_z_m, const TransitionView& t, const CandidatePoolConfig& c) {
  if (storey_rule(t, c)) return !off_storey(z_m, robot_z_m, c.floor_first_band_m);
  return !t.active || off_transition_floor(z_m, t, c);
}

/// The `limit` cheapest frontiers, cost then id.
void keep_nearest(std::vector<RankedFrontier>& f, size_t limit) {
  std::sort(f.begin(), f.end(), [](const RankedFrontier& a, const RankedFrontier& b) {
    if (a.cost != b.cost) return a.cost < b.cost;
    return a.id < b.id;
  });
  if (f.size() > limit) f.resize(limit);
}

}  // namespace

Validation CandidatePoolConfig::validate() const {
  auto bad = [](const std::string& f, const std::string& m) { return ConfigIssue{"Explorer." + f, m}; };
  if (frontier_limit < 1) return bad("frontier_limit", "must be >= 1");
  if (!(floor_first_band_m >= 0) || !std::isfinite(floor_first_band_m))
    return bad("floor_first_band_m", "must be finite and >= 0");
  if (!(transition_band_m >= 0) || !std::isfinite(transition_band_m))
    return bad("transition_band_m", "must be finite and >= 0");
  if (failed_target_retry_steps < 1) return bad("failed_target_retry_steps", "must be >= 1");
  if (goal_refresh_steps < 1) return bad("goal_refresh_steps", "must be >= 1");
  if (!(approach_gap_m >= 0) || !std::isfinite(approach_gap_m))
    return bad("approach_gap_m", "must be finite and >= 0 (0: no F_gap)");
  return std::nullopt;
}

void filter_frontiers(std::vector<RankedFrontier>& f, double robot_z_m, const TransitionView& transition,
                      const CandidatePoolConfig& config) {
  if (storey_rule(transition, config)) {
    // Chain of exploration (Sec. V-A): the current storey is explored before
    // another one. While frontiers within floor_first_band_m of the robot's
    // support height are reachable, the ones beyond (up or down a staircase)
    // wait; when none are left they lead to the next floor.
    auto off = [&](const RankedFrontier& r) { return off_storey(r.z_m, robot_z_m, config.floor_first_band_m); };
    if (!std::all_of(f.begin(), f.end(), off)) f.erase(std::remove_if(f.begin(), f.end(), off), f.end());
  }
  if (transition.active) {
    // During a cross-floor transition only frontiers off the floor the
    // transition started from count, while there are any.
    auto off = [&](const RankedFrontier& r) { return off_transition_floor(r.z_m, transition, config); };
    if (std::any_of(f.begin(), f.end(), off))
      f.erase(std::remove_if(f.begin(), f.end(), [&](const RankedFrontier& r) { return !off(r); }), f.end());
  }
  keep_nearest(f, size_t(config.frontier_limit));
}

CandidatePool::CandidatePool(const Config& config, const CandidatePoolMethod& method)
    : config_(config), method_(method) {
  ensure_valid(config_);
}

const std::vector<Candidate>& CandidatePool::build(const PoolInputs& in) {
  pool_.clear();
  best_target_ = nullptr;
  // Candidates whose goal J_geo(x_r, .) is M_inf are dropped from the pool
  // (one multi-target search): the lexicographic activation of Eq. A would
  // otherwise activate an unreachable target set and leave the robot idle
  // while reachable frontiers exist.
  robot_node_ = in.search.snap_point(in.robot_world);
  add_targets(in);
  add_frontiers(in);
  add_stairs(in);
  add_gap_frontiers(in);
  return pool_;
}

void CandidatePool::add_targets(const PoolInputs& in) {
  targets_.clear();
  for (const SemanticCluster& cl : in.instances.clusters()) {
    if (in.instances.is_landmark(cl.query) || !in.instances.is_reliable(cl)) continue;
    if (target_blocked(cl.id, in.step)) continue;
    targets_.push_back(&cl);
  }
  std::sort(targets_.begin(), targets_.end(),
            [](const SemanticCluster* a, const SemanticCluster* b) { return a->gamma * a->n > b->gamma * b->n; });
  for (const SemanticCluster* cl : targets_) {
    const std::optional<VoxelIndex> goal = cached_goal(in, *cl);
    if (!goal || off_single_floor(*goal, in)) continue;
    const uint32_t source = uint32_t(cl->id);
    pool_.push_back(
        {candidate_key(CandidateKind::TargetObject, source), CandidateKind::TargetObject, *goal, 0.0, source});
    if (best_target_ == nullptr) best_target_ = cl;
  }
  drop_unreachable(in, 0);
}

void CandidatePool::add_frontiers(const PoolInputs& in) {
  const GridGeometry& grid = in.map.geometry();
  ranked_.clear();
  frontier_of_.clear();
  nodes_.clear();
  for (const FrontierCluster& f : in.frontiers.clusters()) {
    if (f.dormant) continue;
    int32_t node = in.search.node_of(f.representative);
    VoxelIndex goal = f.representative;
    if (node < 0) {
      node = in.search.snap(f.representative);
      if (node < 0) continue;
      goal = in.search.voxel_of(node);
    }
    if (off_single_floor(goal, in)) continue;
    ranked_.push_back(
        {(grid.center_of(goal) - in.robot_world).squaredNorm(), f.representative_world.z(), f.id, frontier_of_.size()});
    frontier_of_.push_back(&f);
    nodes_.push_back(node);
  }
  // Rank by J_geo from the robot (one multi-target search), so frontiers
  // that are near but unreachable (the floor below a stairwell, the other
  // side of a wall) do not crowd out reachable ones; unreachable ones drop out.
  const double robot_z = in.robot_world.z();
  if (robot_node_ >= 0 && !ranked_.empty()) {
    costs_.assign(nodes_.size(), kInfiniteCostMm);
    classes_.clear();
    for (size_t i = 0; i < ranked_.size(); ++i)
      classes_.emplace_back(nodes_[i], preferred(ranked_[i].z_m, robot_z, in.transition, config_));
    std::sort(classes_.begin(), classes_.end());
    NearestFrontiersStop stop(classes_, size_t(config_.frontier_limit));
    in.search.search(robot_node_, nodes_, costs_, &stop);
    size_t kept = 0;
    for (size_t i = 0; i < ranked_.size(); ++i)
      if (costs_[i] < kInfiniteCostMm) {
        ranked_[kept] = ranked_[i];
        ranked_[kept++].cost = double(costs_[i]);
      }
    ranked_.resize(kept);
  }
  nodes_.clear();
  filter_frontiers(ranked_, robot_z, in.transition, config_);
  for (const RankedFrontier& r : ranked_) {
    const FrontierCluster& f = *frontier_of_[r.index];
    VoxelIndex goal = f.representative;
    if (in.search.node_of(goal) < 0) goal = in.search.voxel_of(in.search.snap(goal));
    push_frontier(in, f, goal);
  }
}

bool CandidatePool::off_single_floor(const VoxelIndex& goal, const PoolInputs& in) const {
  const double res = in.map.geometry().resolution_m();
  return method_.single_floor && std::abs((goal.z + 1) * res - in.start_floor_z_m) > method_.max_climb_m;
}

void CandidatePool::push_frontier(const PoolInputs& in, const FrontierCluster& f, const VoxelIndex& goal) {
  const double u = method_.value_map ? utility_of(in, f.id, goal) : 0.0;
  const CandidateKind kind =
      f.source == FrontierSource::Semantic ? CandidateKind::SemanticFrontier : CandidateKind::GeometricFrontier;
  pool_.push_back({candidate_key(kind, f.id), kind, goal, u, f.id});
}

void CandidatePool::add_stairs(const PoolInputs& in) {
  // O_stair: reliable stair landmarks, least used first (Sec. V-A: only when
  // neither O_tar nor F is non-empty, so their goals are computed only then).
  if (!pool_.empty() || !method_.stairs) return;
  int min_uses = std::numeric_limits<int>::max();
  stairs_.clear();
  for (const SemanticCluster& cl : in.instances.clusters()) {
    if (!in.instances.is_landmark(cl.query) || !in.instances.is_reliable(cl)) continue;
    if (in.transition.active && cl.id == in.transition.stair) continue;
    const std::optional<VoxelIndex> goal = cached_goal(in, cl);
    if (!goal) continue;
    stairs_.emplace_back(&cl, *goal);
    min_uses = std::min(min_uses, stair_uses_of(cl.id));
  }
  const size_t first_stair = pool_.size();
  for (const auto& [cl, goal] : stairs_)
    if (stair_uses_of(cl->id) <= min_uses) {
      const uint32_t source = uint32_t(cl->id);
      pool_.push_back(
          {candidate_key(CandidateKind::StairLandmark, source), CandidateKind::StairLandmark, goal, 0.0, source});
    }
  drop_unreachable(in, first_stair);
}

int32_t nearest_settled_node(const PathSearch& search, const Vec3& point_world, double max_m) {
  int32_t best = -1;
  double best_d2 = max_m * max_m;
  const int32_t bound = int32_t(search.node_id_bound());
  for (int32_t n = 0; n < bound; ++n) {
    if (!search.is_node(n) || search.settled_cost(n) >= kInfiniteCostMm) continue;
    const double d2 = (search.geometry().center_of(search.voxel_of(n)) - point_world).squaredNorm();
    if (d2 < best_d2 || (best < 0 && d2 == best_d2)) {
      best = n;
      best_d2 = d2;
    }
  }
  return best;
}

void CandidatePool::add_gap_frontiers(const PoolInputs& in) {
  // F_gap: with nothing else to do, walk to where the path graph ends nearest
  // an unreachable frontier and look. A tread whose front is hidden under
  // the nosing above, or a doorway the inflation closed, leaves a gap in
  // M_trav that only a closer view can bridge. Arriving makes the frontier
  // dormant (reached but not cleared), so each is approached once.
  if (!pool_.empty() || robot_node_ < 0 || !(config_.approach_gap_m > 0)) return;
  nodes_.clear();
  costs_.clear();
  in.search.search(robot_node_, nodes_, costs_);  // no targets: settles every reachable node
  ranked_.clear();
  frontier_of_.clear();
  gap_goals_.clear();
  for (const FrontierCluster& f : in.frontiers.clusters()) {
    if (f.dormant) continue;
    const int32_t node = nearest_settled_node(in.search, f.representative_world, config_.approach_gap_m);
    if (node < 0) continue;
    const VoxelIndex& goal = in.search.voxel_of(node);
    if (off_single_floor(goal, in)) continue;
    ranked_.push_back({double(in.search.settled_cost(node)), f.representative_world.z(), f.id, frontier_of_.size()});
    frontier_of_.push_back(&f);
    gap_goals_.push_back(goal);
  }
  keep_nearest(ranked_, size_t(config_.frontier_limit));
  for (const RankedFrontier& r : ranked_) {
    const FrontierCluster& f = *frontier_of_[r.index];
    const VoxelIndex& goal = gap_goals_[r.index];
    push_frontier(in, f, goal);
  }
}

void CandidatePool::drop_unreachable(const PoolInputs& in, size_t from) {
  if (from >= pool_.size()) return;
  nodes_.clear();
  for (size_t i = from; i < pool_.size(); ++i) {
    int32_t n = in.search.node_of(pool_[i].goal);
    if (n < 0) n = in.search.snap(pool_[i].goal);
    nodes_.push_back(n);
  }
  costs_.assign(nodes_.size(), kInfiniteCostMm);
  if (robot_node_ >= 0) in.search.search(robot_node_, nodes_, costs_);
  size_t kept = from;
  for (size_t i = from; i < pool_.size(); ++i)
    if (costs_[i - from] < kInfiniteCostMm) pool_[kept++] = pool_[i];
  pool_.resize(kept);
  nodes_.clear();
}

bool CandidatePool::target_blocked(int cluster, int step) {
  for (size_t i = 0; i < failed_targets_.size(); ++i)
    if (failed_targets_[i].first == cluster) {
      if (step - failed_targets_[i].second < config_.failed_target_retry_steps) return true;
      failed_targets_.erase(failed_targets_.begin() + long(i));
      for (CachedGoal& g : goal_cache_)
        if (g.cluster == cluster) g.step = std::numeric_limits<int>::min() / 2;  // fresh goal voxel
      return false;
    }
  return false;
}

bool CandidatePool::target_ever_failed(int cluster) const {
  return std::any_of(failed_targets_.begin(), failed_targets_.end(), [&](const auto& f) { return f.first == cluster; });
}

void CandidatePool::fail_target(int cluster, int step) {
  if (!target_ever_failed(cluster)) failed_targets_.emplace_back(cluster, step);
}

int CandidatePool::stair_uses_of(int cluster) const {
  for (const auto& [id, n] : stair_uses_)
    if (id == cluster) return n;
  return 0;
}

void CandidatePool::fail_stair(int cluster) {
  add_stair_use(cluster);
  add_stair_use(cluster);
}

void CandidatePool::add_stair_use(int cluster) {
  for (auto& [id, n] : stair_uses_)
    if (id == cluster) {
      ++n;
      return;
    }
  stair_uses_.emplace_back(cluster, 1);
}

std::optional<VoxelIndex> CandidatePool::cached_goal(const PoolInputs& in, const SemanticCluster& c) {
  for (CachedGoal& g : goal_cache_)
    if (g.cluster == c.id) {
      if (in.step - g.step >= config_.goal_refresh_steps || (g.goal && !in.trav.is_traversable(*g.goal))) {
        g.goal = in.instances.goal_voxel(c, in.trav, &in.map);
        g.step = in.step;
      }
      return g.goal;
    }
  goal_cache_.push_back({c.id, in.step, in.instances.goal_voxel(c, in.trav, &in.map)});
  return goal_cache_.back().goal;
}

double CandidatePool::utility_of(const PoolInputs& in, uint32_t frontier, const VoxelIndex& goal) {
  // Semantic utility per frontier id, refreshed every few steps
  // (ValueMap::utility is O(radius^3)).
  const int refresh = config_.goal_refresh_steps / 2 + 1;
  for (CachedUtility& e : utility_cache_)
    if (e.frontier == frontier) {
      if (in.step - e.step >= refresh || !(e.goal == goal)) {
        e.u = std::clamp(in.value.utility(goal, in.trav), 0.0, 1.0);
        e.step = in.step;
        e.goal = goal;
      }
      return e.u;
    }
  if (utility_cache_.size() > 256) utility_cache_.erase(utility_cache_.begin(), utility_cache_.begin() + 128);
  utility_cache_.push_back({frontier, in.step, goal, std::clamp(in.value.utility(goal, in.trav), 0.0, 1.0)});
  return utility_cache_.back().u;
}

}  // namespace travexplorer
