#include "travexplorer/planning/tour_planner.hpp"

#include <algorithm>
#include <cmath>
#include <string>
#include <unordered_set>

namespace travexplorer {
namespace {

/// Lower bound (mm) of any path cost between voxel a and a node in box b:
/// J_step rounds its length term up, so a path costs at least the Euclidean
/// distance between its end voxel centres.
double lower_bound_mm(const VoxelIndex& a, const IndexBox& b, double resolution_m) {
  const double dx = std::max({0, b.min.x - a.x, a.x - b.max.x});
  const double dy = std::max({0, b.min.y - a.y, a.y - b.max.y});
  const double dz = std::max({0, b.min.z - a.z, a.z - b.max.z});
  return std::floor(1000.0 * resolution_m * std::sqrt(dx * dx + dy * dy + dz * dz)) - 1.0;
}

bool is_frontier(CandidateKind k) {
  return k == CandidateKind::GeometricFrontier || k == CandidateKind::SemanticFrontier;
}

}  // namespace

Validation TourPlannerConfig::validate() const {
  auto bad = [](const char* field, const std::string& msg) {
    return Validation{ConfigIssue{std::string("TourPlanner.") + field, msg}};
  };
  if (!(lambda_g_m >= 0.0) || !std::isfinite(lambda_g_m))
    return bad("lambda_g_m", "must be >= 0 (got " + std::to_string(lambda_g_m) + ")");
  if (!(lambda_s_m > lambda_g_m) || !std::isfinite(lambda_s_m))
    return bad("lambda_s_m", "must be > lambda_g_m = " + std::to_string(lambda_g_m) + " (got " +
                                 std::to_string(lambda_s_m) + ")");
  if (!(lambda_value_m >= 0.0) || lambda_value_m > 1000.0)
    return bad("lambda_value_m", "must be in [0, 1000] (got " + std::to_string(lambda_value_m) + ")");
  if (lambda_s_m + lambda_value_m > 1000.0)
    return bad("lambda_s_m", "lambda_s_m + lambda_value_m must be <= 1000 m");
  if (Validation issue = atsp.validate()) {
    issue->field = "TourPlanner.atsp." + issue->field;
    return issue;
  }
  return std::nullopt;
}

TourPlanner::TourPlanner(const Config& config) : config_(config), solver_((ensure_valid(config), config.atsp)) {}

ActiveSet TourPlanner::activate(std::span<const Candidate> pool, std::vector<size_t>& active) {
  active.clear();
  for (size_t i = 0; i < pool.size(); ++i)
    if (pool[i].kind == CandidateKind::TargetObject) active.push_back(i);
  if (!active.empty()) return ActiveSet::TargetObjects;
  for (size_t i = 0; i < pool.size(); ++i)
    if (is_frontier(pool[i].kind)) active.push_back(i);
  if (!active.empty()) return ActiveSet::Frontiers;
  for (size_t i = 0; i < pool.size(); ++i)
    if (pool[i].kind == CandidateKind::StairLandmark) active.push_back(i);
  return active.empty() ? ActiveSet::None : ActiveSet::StairLandmarks;
}

int64_t TourPlanner::front_cost_mm(const Candidate& c) const {
  double j = 0.0;
  if (c.kind == CandidateKind::GeometricFrontier) j = config_.lambda_g_m;
  if (c.kind == CandidateKind::SemanticFrontier) j = config_.lambda_s_m;
  if (is_frontier(c.kind)) j += config_.lambda_value_m * (1.0 - c.utility);
  return int64_t(std::llround(1000.0 * j));
}

void TourPlanner::validate_row(const PathSearch& search, Row& row) const {
  if (row.version == search.version()) return;
  const std::optional<IndexBox> box = search.changed_since(row.version);
  if (!box) {
    row.to.clear();
  } else if (!box->empty()) {
    const double r = search.geometry().resolution_m();
    const double from_source = row.source_ok ? lower_bound_mm(row.source, *box, r) : -1.0;
    for (auto it = row.to.begin(); it != row.to.end();) {
      // A change inside the box can alter J(s, t) only through a path via the
      // box, which costs at least lb(s, B) + lb(B, t); unreachable entries
      // are always dropped (any new node may connect them).
      const bool keep = row.source_ok && it->second.cost_mm < kInfiniteCostMm &&
                        from_source + lower_bound_mm(it->second.target, *box, r) > double(it->second.cost_mm);
      it = keep ? std::next(it) : row.to.erase(it);
    }
  }
  row.version = search.version();
}

const TourPlan& TourPlanner::plan(PathSearch& search, const VoxelIndex& robot_voxel,
                                  std::span<const Candidate> pool) {
  std::unordered_set<uint64_t> ids;
  for (const Candidate& c : pool) {
    TRAVEXPLORER_ASSERT(ids.insert(c.id).second, "candidate ids must be unique in a pool");
    TRAVEXPLORER_ASSERT(c.utility >= 0.0 && c.utility <= 1.0, "utility must be in [0, 1]");
  }
  // Rows of candidates that left the pool are dropped once they dominate.
  if (rows_.size() > 2 * pool.size() + 64)
    for (auto it = rows_.begin(); it != rows_.end();) it = ids.count(it->first) ? std::next(it) : rows_.erase(it);
  plan_ = TourPlan{};
  plan_.active = activate(pool, active_);
  const size_t n = active_.size();
  if (n == 0) return plan_;

  // Snapped goal nodes of A.
  nodes_.assign(n, -1);
  for (size_t k = 0; k < n; ++k) nodes_[k] = search.snap(pool[active_[k]].goal);

  // Rows C_AA: reuse a cached row when it is still valid for every target.
  CostMatrix C(int(n), 0);
  costs_.resize(n);
  for (size_t i = 0; i < n; ++i) {
    const Candidate& ci = pool[active_[i]];
    Row& row = rows_[ci.id];
    const bool source_ok = nodes_[i] >= 0;
    const VoxelIndex source = source_ok ? search.voxel_of(nodes_[i]) : ci.goal;
    if (row.source_ok != source_ok || !(row.source == source)) {
      row = Row{};
      row.source = source;
      row.source_ok = source_ok;
      row.version = search.version();
    }
    validate_row(search, row);
    bool complete = true;
    for (size_t j = 0; j < n && complete; ++j) {
      if (j == i) continue;
      auto it = row.to.find(pool[active_[j]].id);
      const VoxelIndex target = nodes_[j] >= 0 ? search.voxel_of(nodes_[j]) : pool[active_[j]].goal;
      complete = it != row.to.end() && it->second.target == target && nodes_[j] >= 0;
    }
    if (complete) {
      ++plan_.rows_reused;
    } else {
      ++plan_.rows_computed;
      search.search(nodes_[i], nodes_, costs_);
      for (size_t j = 0; j < n; ++j) {
        if (j == i) continue;
        const uint64_t id = pool[active_[j]].id;
        if (nodes_[j] < 0) {
          row.to.erase(id);
          continue;
        }
        row.to[id] = Entry{search.voxel_of(nodes_[j]), source_ok ? costs_[j] : kInfiniteCostMm};
      }
    }
    for (size_t j = 0; j < n; ++j) {
      if (j == i) continue;
      auto it = row.to.find(pool[active_[j]].id);
      const uint32_t geo = (it == row.to.end() || nodes_[j] < 0) ? kInfiniteCostMm : it->second.cost_mm;
      C(int(i), int(j)) = geo >= kInfiniteCostMm ? int64_t(kInfiniteCostMm)
                                                 : int64_t(geo) + front_cost_mm(pool[active_[j]]);
    }
  }

  // Robot row last, so the search's parents give the path to the next goal.
  const int32_t robot = search.snap(robot_voxel);
  std::vector<int64_t> robot_row(n, int64_t(kInfiniteCostMm));
  std::vector<uint32_t> robot_geo(n, kInfiniteCostMm);
  if (robot >= 0) {
    search.search(robot, nodes_, robot_geo);
    for (size_t j = 0; j < n; ++j)
      if (robot_geo[j] < kInfiniteCostMm) robot_row[j] = int64_t(robot_geo[j]) + front_cost_mm(pool[active_[j]]);
  }
  const CostMatrix G = make_open_tour_matrix(robot_row, C);
  std::vector<int> order;
  if (n == 1) {
    order = {0, 1};
  } else {
    const AtspResult result = solver_.solve(G);
    order = rotate_to_start(result.tour, 0);
  }
  plan_.tour_cost_mm = path_length(G, order);
  for (size_t k = 1; k < order.size(); ++k) {
    const size_t a = size_t(order[k] - 1);
    plan_.order.push_back(active_[a]);
    plan_.robot_cost_mm.push_back(robot_geo[a]);
  }
  // Next goal: the first of the tour; if the solver left an unreachable one
  // first, the cheapest reachable candidate.
  size_t first = size_t(order[1] - 1);
  if (robot_geo[first] >= kInfiniteCostMm) {
    for (size_t a = 0; a < n; ++a)
      if (robot_geo[a] < kInfiniteCostMm && (robot_geo[first] >= kInfiniteCostMm || robot_row[a] < robot_row[first]))
        first = a;
  }
  if (robot_geo[first] < kInfiniteCostMm) {
    plan_.next = active_[first];
    plan_.path = search.path(nodes_[first]);
  }
  return plan_;
}

std::optional<uint32_t> TourPlanner::cached_cost(uint64_t from_id, uint64_t to_id) const {
  auto r = rows_.find(from_id);
  if (r == rows_.end()) return std::nullopt;
  auto e = r->second.to.find(to_id);
  if (e == r->second.to.end()) return std::nullopt;
  return e->second.cost_mm;
}

}  // namespace travexplorer
