#include "travexplorer/planning/tour_planner.hpp"

#include <algorithm>
#include <cmath>
#include <string>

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

uint64_t mix_id(uint64_t h) {
  h = (h ^ (h >> 30)) * 0xBF58476D1CE4E5B9ull;
  h = (h ^ (h >> 27)) * 0x94D049BB133111EBull;
  return h ^ (h >> 31);
}

}  // namespace

const char* to_string(CandidateKind kind) {
  switch (kind) {
    case CandidateKind::TargetObject: return "target_object";
    case CandidateKind::StairLandmark: return "stair_landmark";
    case CandidateKind::GeometricFrontier: return "geometric_frontier";
    case CandidateKind::SemanticFrontier: return "semantic_frontier";
  }
  return "?";
}
const char* to_string(ActiveSet set) {
  switch (set) {
    case ActiveSet::None: return "none";
    case ActiveSet::TargetObjects: return "target_objects";
    case ActiveSet::Frontiers: return "frontiers";
    case ActiveSet::StairLandmarks: return "stair_landmarks";
  }
  return "?";
}
Validation TourPlannerConfig::validate() const {
  auto bad = [](const char* field, const std::string& msg) {
    return Validation{ConfigIssue{std::string("TourPlanner.") + field, msg}};
  };
  if (!(lambda_g_m >= 0.0) || !std::isfinite(lambda_g_m))
    return bad("lambda_g_m", "must be >= 0 (got " + std::to_string(lambda_g_m) + ")");
  if (!(lambda_s_m > lambda_g_m) || !std::isfinite(lambda_s_m))
    return bad("lambda_s_m",
               "must be > lambda_g_m = " + std::to_string(lambda_g_m) + " (got " + std::to_string(lambda_s_m) + ")");
  if (!(lambda_value_m >= 0.0) || lambda_value_m > 1000.0)
    return bad("lambda_value_m", "must be in [0, 1000] (got " + std::to_string(lambda_value_m) + ")");
  if (lambda_s_m + lambda_value_m > 1000.0) return bad("lambda_s_m", "lambda_s_m + lambda_value_m must be <= 1000 m");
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

int64_t TourPlanner::find_slot(uint64_t id) const {
  if (table_slots_.empty()) return -1;
  const size_t mask = table_slots_.size() - 1;
  for (size_t s = mix_id(id) & mask;; s = (s + 1) & mask) {
    if (table_slots_[s] < 0) return -1;
    if (table_keys_[s] == id) return table_slots_[s];
  }
}

void TourPlanner::grow(size_t capacity) {
  // Slots keep their numbers; the entry matrix is re-laid out for the new stride.
  std::vector<Entry> entries(capacity * capacity);
  for (size_t r = 0; r < capacity_; ++r)
    std::copy(entries_.begin() + std::ptrdiff_t(r * capacity_), entries_.begin() + std::ptrdiff_t((r + 1) * capacity_),
              entries.begin() + std::ptrdiff_t(r * capacity));
  entries_.swap(entries);
  slots_.resize(capacity);
  for (size_t s = capacity; s-- > capacity_;) free_slots_.push_back(uint32_t(s));  // lowest first out
  capacity_ = capacity;
  // The id table stays at most half full.
  std::vector<uint64_t> keys(4 * capacity, 0);
  std::vector<int32_t> heads(4 * capacity, -1);
  keys.swap(table_keys_);
  heads.swap(table_slots_);
  const size_t mask = table_slots_.size() - 1;
  for (size_t i = 0; i < heads.size(); ++i) {
    if (heads[i] < 0) continue;
    size_t s = mix_id(keys[i]) & mask;
    while (table_slots_[s] >= 0) s = (s + 1) & mask;
    table_keys_[s] = keys[i];
    table_slots_[s] = heads[i];
  }
}

uint32_t TourPlanner::insert_slot(uint64_t id) {
  if (free_slots_.empty()) grow(std::max<size_t>(16, 2 * capacity_));
  const uint32_t slot = free_slots_.back();
  free_slots_.pop_back();
  const size_t mask = table_slots_.size() - 1;
  size_t s = mix_id(id) & mask;
  while (table_slots_[s] >= 0) s = (s + 1) & mask;
  table_keys_[s] = id;
  table_slots_[s] = int32_t(slot);
  Slot& sl = slots_[slot];
  sl = Slot{};
  sl.id = id;
  sl.used = true;
  // A reused slot must not inherit the entries of its previous id.
  for (size_t t = 0; t < capacity_; ++t) {
    entry(slot, uint32_t(t)).valid = false;
    entry(uint32_t(t), slot).valid = false;
  }
  ++used_slots_;
  return slot;
}

void TourPlanner::erase_slot(uint32_t slot) {
  const uint64_t id = slots_[slot].id;
  const size_t mask = table_slots_.size() - 1;
  size_t hole = mix_id(id) & mask;
  while (table_slots_[hole] != int32_t(slot)) hole = (hole + 1) & mask;
  // Backward-shift deletion.
  for (size_t j = (hole + 1) & mask; table_slots_[j] >= 0; j = (j + 1) & mask) {
    const size_t home = mix_id(table_keys_[j]) & mask;
    const bool stays = hole < j ? (home > hole && home <= j) : (home > hole || home <= j);
    if (stays) continue;
    table_keys_[hole] = table_keys_[j];
    table_slots_[hole] = table_slots_[j];
    hole = j;
  }
  table_slots_[hole] = -1;
  slots_[slot] = Slot{};
  free_slots_.push_back(slot);
  --used_slots_;
}

void TourPlanner::clear_cache() {
  for (Slot& s : slots_) s.has_row = false;
  for (Entry& e : entries_) e.valid = false;
}

void TourPlanner::validate_row(const PathSearch& search, uint32_t slot) {
  Slot& row = slots_[slot];
  if (row.version == search.version()) return;
  const std::optional<IndexBox> box = search.changed_since(row.version);
  if (!box) {
    for (size_t t = 0; t < capacity_; ++t) entry(slot, uint32_t(t)).valid = false;
  } else if (!box->empty()) {
    const double r = search.geometry().resolution_m();
    const double from_source = row.source_ok ? lower_bound_mm(row.source, *box, r) : -1.0;
    for (size_t t = 0; t < capacity_; ++t) {
      Entry& e = entry(slot, uint32_t(t));
      if (!e.valid) continue;
      // A change inside the box can alter J(s, t) only through a path via the
      // box (changed_since() grows it to both ends of every changed edge),
      // which costs at least lb(s, B) + lb(B, t); unreachable entries are
      // always dropped (any new node may connect them).
      e.valid = row.source_ok && e.cost_mm < kInfiniteCostMm &&
                from_source + lower_bound_mm(e.target, *box, r) > double(e.cost_mm);
    }
  }
  row.version = search.version();
}

void TourPlanner::assign_slots(std::span<const Candidate> pool) {
  // Slots of the pool; ids must be unique in it.
  if (++plan_stamp_ == 0) {
    for (Slot& s : slots_) s.seen = 0;
    plan_stamp_ = 1;
  }
  pool_slots_.resize(pool.size());
  size_t missing = 0;
  for (size_t k = 0; k < pool.size(); ++k) {
    const Candidate& c = pool[k];
    TRAVEXPLORER_ASSERT(c.utility >= 0.0 && c.utility <= 1.0, "utility must be in [0, 1]");
    const int64_t s = find_slot(c.id);
    pool_slots_[k] = s < 0 ? UINT32_MAX : uint32_t(s);
    if (s < 0) {
      ++missing;
      continue;
    }
    TRAVEXPLORER_ASSERT(slots_[size_t(s)].seen != plan_stamp_, "candidate ids must be unique in a pool");
    slots_[size_t(s)].seen = plan_stamp_;
  }
  // Slots of candidates that left the pool are dropped once they dominate.
  if (used_slots_ + missing > 2 * pool.size() + 64)
    for (size_t s = 0; s < capacity_; ++s)
      if (slots_[s].used && slots_[s].seen != plan_stamp_) erase_slot(uint32_t(s));
  for (size_t k = 0; k < pool.size(); ++k) {
    if (pool_slots_[k] != UINT32_MAX) continue;
    TRAVEXPLORER_ASSERT(find_slot(pool[k].id) < 0, "candidate ids must be unique in a pool");
    pool_slots_[k] = insert_slot(pool[k].id);
    slots_[pool_slots_[k]].seen = plan_stamp_;
  }
}

void TourPlanner::search_robot_row(PathSearch& search, const VoxelIndex& robot_voxel, std::span<const Candidate> pool) {
  // The caller's ranking has just searched from the robot, so this search
  // resumes that tree (PathSearch::search). The paths to the reachable
  // candidates are kept, as the rows' searches replace the parents.
  const size_t n = active_.size();
  const int32_t robot = search.snap(robot_voxel);
  robot_row_.assign(n, int64_t(kInfiniteCostMm));
  robot_geo_.assign(n, kInfiniteCostMm);
  if (robot_paths_.size() < n) robot_paths_.resize(n);
  if (robot < 0) return;
  search.search(robot, nodes_, robot_geo_);
  for (size_t j = 0; j < n; ++j)
    if (robot_geo_[j] < kInfiniteCostMm) {
      robot_row_[j] = int64_t(robot_geo_[j]) + front_cost_mm(pool[active_[j]]);
      search.path(nodes_[j], robot_paths_[j]);
    }
}

void TourPlanner::search_row(PathSearch& search, size_t i) {
  const size_t n = active_.size();
  const uint32_t si = active_slots_[i];
  // The entries still missing; an unsnapped source or target is M_inf without a search.
  missing_.clear();
  for (size_t j = 0; j < n && nodes_[i] >= 0; ++j) {
    if (j == i || nodes_[j] < 0) continue;
    const Entry& e = entry(si, active_slots_[j]);
    if (!(e.valid && e.target == targets_[j])) missing_.push_back(j);
  }
  if (missing_.empty()) {
    ++plan_.rows_reused;
    return;
  }
  // The search stops at the farthest missing target, not the farthest of all.
  ++plan_.rows_computed;
  row_nodes_.clear();
  for (const size_t j : missing_) row_nodes_.push_back(nodes_[j]);
  costs_.resize(row_nodes_.size());
  search.search(nodes_[i], row_nodes_, costs_);
  const int64_t pen_i = search.penalty_mm(nodes_[i]);
  for (size_t k = 0; k < missing_.size(); ++k) {
    const size_t j = missing_[k];
    Entry& e = entry(si, active_slots_[j]);
    e.valid = true;
    e.target = targets_[j];
    e.cost_mm = costs_[k];
    Entry& back = entry(active_slots_[j], si);  // the column, by symmetry
    back.valid = true;
    back.target = targets_[i];
    back.cost_mm = costs_[k] >= kInfiniteCostMm
                       ? kInfiniteCostMm
                       : uint32_t(int64_t(costs_[k]) + pen_i - int64_t(search.penalty_mm(nodes_[j])));
  }
}

void TourPlanner::search_rows(PathSearch& search) {
  // Rows C_AA. A row is reused when every needed entry is cached and still
  // valid; otherwise one multi-target search fills its missing entries.
  // J_geo is symmetric up to the end penalties (the edge set and the step
  // lengths are symmetric, and a path pays Phi at every node but its source):
  // J(j, i) = J(i, j) + pen(j) - pen(i), so a searched row also fills its
  // column. New and moved candidates are searched first; their columns then
  // complete the rows of the unchanged ones, so a replan searches one row per
  // changed candidate (plus rows cut by a graph change), not n.
  const size_t n = active_.size();
  row_state_.assign(n, 0);  // 1: reset this replan
  for (size_t i = 0; i < n; ++i) {
    const uint32_t si = active_slots_[i];
    Slot& row = slots_[si];
    const bool source_ok = nodes_[i] >= 0;
    if (!row.has_row || row.source_ok != source_ok || !(row.source == targets_[i])) {
      row.has_row = true;
      row.source = targets_[i];
      row.source_ok = source_ok;
      row.version = search.version();
      for (size_t t = 0; t < capacity_; ++t) entry(si, uint32_t(t)).valid = false;
      row_state_[i] = 1;
    }
    validate_row(search, si);
  }
  // Reset rows first, then the rest, each in pool order.
  for (int pass = 0; pass < 2; ++pass)
    for (size_t i = 0; i < n; ++i)
      if ((row_state_[i] == 1) == (pass == 0)) search_row(search, i);
}

void TourPlanner::fill_matrix(CostMatrix& G, std::span<const Candidate> pool) const {
  const size_t n = active_.size();
  for (size_t i = 0; i < n; ++i) {
    const uint32_t si = active_slots_[i];
    G(int(i) + 1, 0) = 0;  // c_{A,r} = 0: the open tour
    for (size_t j = 0; j < n; ++j) {
      if (j == i) {
        G(int(i) + 1, int(j) + 1) = 0;
        continue;
      }
      const Entry& e = entries_[size_t(si) * capacity_ + active_slots_[j]];
      const bool known = nodes_[i] >= 0 && nodes_[j] >= 0 && e.valid && e.target == targets_[j];
      const uint32_t geo = known ? e.cost_mm : kInfiniteCostMm;
      G(int(i) + 1, int(j) + 1) =
          geo >= kInfiniteCostMm ? int64_t(kInfiniteCostMm) : int64_t(geo) + front_cost_mm(pool[active_[j]]);
    }
  }
  G(0, 0) = 0;
  for (size_t j = 0; j < n; ++j) G(0, int(j) + 1) = robot_row_[j];  // c_{r,A}
}

CostMatrix& TourPlanner::matrix_of_size(int m) {
  CostMatrix* gp = &g_large_;
  if (m <= kMaxCachedMatrix) {
    if (g_by_size_.size() <= size_t(m)) g_by_size_.resize(size_t(m) + 1);
    gp = &g_by_size_[size_t(m)];
  }
  if (gp->size() != m) *gp = CostMatrix(m, 0);
  return *gp;
}

const TourPlan& TourPlanner::plan(PathSearch& search, const VoxelIndex& robot_voxel, std::span<const Candidate> pool) {
  assign_slots(pool);
  plan_.active = activate(pool, active_);
  plan_.order.clear();
  plan_.next.reset();
  plan_.robot_cost_mm.clear();
  plan_.tour_cost_mm = 0;
  plan_.rows_computed = 0;
  plan_.rows_reused = 0;
  const size_t n = active_.size();
  if (n == 0) {
    plan_.path.reset();
    return plan_;
  }

  // Snapped goal nodes of A.
  nodes_.resize(n);
  targets_.resize(n);
  active_slots_.resize(n);
  for (size_t k = 0; k < n; ++k) {
    nodes_[k] = search.snap(pool[active_[k]].goal);
    targets_[k] = nodes_[k] >= 0 ? search.voxel_of(nodes_[k]) : pool[active_[k]].goal;
    active_slots_[k] = pool_slots_[active_[k]];
  }
  search_robot_row(search, robot_voxel, pool);
  search_rows(search);
  CostMatrix& G = matrix_of_size(int(n) + 1);  // Eq. C_G: node 0 the robot, node k + 1 candidate k
  fill_matrix(G, pool);

  order_.clear();
  if (n == 1) {
    order_.push_back(0);
    order_.push_back(1);
  } else {
    const AtspResult result = solver_.solve(G);
    // Rotate the closed tour to start at the robot.
    const auto start = std::find(result.tour.begin(), result.tour.end(), 0);
    TRAVEXPLORER_ASSERT(start != result.tour.end(), "the robot is on the tour");
    order_.insert(order_.end(), start, result.tour.end());
    order_.insert(order_.end(), result.tour.begin(), start);
  }
  plan_.tour_cost_mm = path_length(G, order_);
  for (size_t k = 1; k < order_.size(); ++k) {
    const size_t a = size_t(order_[k] - 1);
    plan_.order.push_back(active_[a]);
    plan_.robot_cost_mm.push_back(robot_geo_[a]);
  }
  // Next goal: the first of the tour; if the solver left an unreachable one
  // first, the cheapest reachable candidate.
  size_t first = size_t(order_[1] - 1);
  if (robot_geo_[first] >= kInfiniteCostMm) {
    for (size_t a = 0; a < n; ++a)
      if (robot_geo_[a] < kInfiniteCostMm &&
          (robot_geo_[first] >= kInfiniteCostMm || robot_row_[a] < robot_row_[first]))
        first = a;
  }
  if (robot_geo_[first] < kInfiniteCostMm) {
    plan_.next = active_[first];
    if (!plan_.path) plan_.path.emplace();
    std::swap(*plan_.path, robot_paths_[first]);
  } else {
    plan_.path.reset();
  }
  return plan_;
}

std::optional<uint32_t> TourPlanner::cached_cost(uint64_t from_id, uint64_t to_id) const {
  const int64_t a = find_slot(from_id), b = find_slot(to_id);
  if (a < 0 || b < 0 || !slots_[size_t(a)].has_row) return std::nullopt;
  const Entry& e = entries_[size_t(a) * capacity_ + size_t(b)];
  if (!e.valid) return std::nullopt;
  return e.cost_mm;
}

}  // namespace travexplorer
