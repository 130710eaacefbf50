#include "travexplorer/planning/path_search.hpp"

#include <algorithm>
#include <cmath>
#include <queue>
#include <string>

#include "travexplorer/map/esdf.hpp"
#include "travexplorer/map/traversability_layer.hpp"

namespace travexplorer {
namespace {

constexpr size_t kMaxLoggedChanges = 64;

bool xyz_less(const VoxelIndex& a, const VoxelIndex& b) {
  if (a.x != b.x) return a.x < b.x;
  if (a.y != b.y) return a.y < b.y;
  return a.z < b.z;
}

uint64_t column_key(int32_t x, int32_t y) { return (uint64_t(uint32_t(x)) << 32) | uint64_t(uint32_t(y)); }

uint64_t mix(uint64_t h) {
  h = (h ^ (h >> 30)) * 0xBF58476D1CE4E5B9ull;
  h = (h ^ (h >> 27)) * 0x94D049BB133111EBull;
  return h ^ (h >> 31);
}

std::string num(double v) { return std::to_string(v); }

}  // namespace

Validation PathSearchConfig::validate(double resolution_m) const {
  auto bad = [](const char* field, const std::string& msg) {
    return Validation{ConfigIssue{std::string("PathSearch.") + field, msg}};
  };
  if (!(resolution_m > 0.0) || !std::isfinite(resolution_m))
    return bad("resolution_m", "must be > 0 (got " + num(resolution_m) + ")");
  if (!(foothold_radius_m >= resolution_m) || !std::isfinite(foothold_radius_m))
    return bad("foothold_radius_m", "must be >= resolution " + num(resolution_m) + " (got " + num(foothold_radius_m) + ")");
  if (foothold_radius_m > 16 * resolution_m)
    return bad("foothold_radius_m", "must be <= 16 voxels (got " + num(foothold_radius_m) + ")");
  if (!(max_climb_m >= 0.0) || max_climb_m > 32 * resolution_m)
    return bad("max_climb_m", "must be in [0, 32 voxels] (got " + num(max_climb_m) + ")");
  if (!(lambda_esdf_m >= 0.0) || lambda_esdf_m > 10.0)
    return bad("lambda_esdf_m", "must be in [0, 10] (got " + num(lambda_esdf_m) + ")");
  if (!(d_safe_m > 0.0) || !std::isfinite(d_safe_m))
    return bad("d_safe_m", "must be > 0 (got " + num(d_safe_m) + ")");
  if (!(snap_radius_m >= 0.0) || snap_radius_m > 64 * resolution_m)
    return bad("snap_radius_m", "must be in [0, 64 voxels] (got " + num(snap_radius_m) + ")");
  return std::nullopt;
}

PathSearch::PathSearch(const Config& config, const GridGeometry& geometry)
    : config_(config), geometry_(geometry) {
  if (Validation issue = config_.validate(geometry.resolution_m())) throw ConfigError(*issue);
  const double r = geometry_.resolution_m();
  climb_voxels_ = int32_t(std::floor(config_.max_climb_m / r + 1e-6));
  const double reach = config_.foothold_radius_m / r;
  const int32_t R = int32_t(std::floor(reach + 1e-6));
  for (int32_t dy = -R; dy <= R; ++dy)
    for (int32_t dx = -R; dx <= R; ++dx)
      if ((dx != 0 || dy != 0) && double(dx * dx + dy * dy) <= reach * reach + 1e-6) offsets_.push_back({dx, dy});
  // Common 8-neighbours of (0, 0) and each long offset.
  via_begin_.push_back(0);
  for (const Offset& o : offsets_) {
    if (std::max(std::abs(o.dx), std::abs(o.dy)) >= 2)
      for (int32_t dy = -1; dy <= 1; ++dy)
        for (int32_t dx = -1; dx <= 1; ++dx)
          if ((dx != 0 || dy != 0) && std::abs(o.dx - dx) <= 1 && std::abs(o.dy - dy) <= 1) via_.push_back({dx, dy});
    via_begin_.push_back(uint32_t(via_.size()));
  }
  const int32_t span = 2 * climb_voxels_ + 1;
  offset_len_mm_.resize(offsets_.size() * size_t(span));
  uint32_t max_len = 0;
  for (size_t o = 0; o < offsets_.size(); ++o)
    for (int32_t dz = -climb_voxels_; dz <= climb_voxels_; ++dz) {
      const double len = 1000.0 * r *
                          std::sqrt(double(offsets_[o].dx * offsets_[o].dx + offsets_[o].dy * offsets_[o].dy + dz * dz));
      const uint32_t mm = uint32_t(std::ceil(len - 1e-9));
      offset_len_mm_[o * size_t(span) + size_t(dz + climb_voxels_)] = mm;
      max_len = std::max(max_len, mm);
    }
  const uint32_t max_edge = max_len + uint32_t(std::lround(1000.0 * config_.lambda_esdf_m));
  uint32_t buckets = 1;
  while (buckets <= max_edge) buckets <<= 1;
  buckets_.resize(buckets);
  bucket_mask_ = buckets - 1;
}

void PathSearch::rebuild(const TraversabilityLayer& trav, const Esdf* esdf) {
  std::vector<VoxelIndex> voxels;
  voxels.reserve(voxels_.size() + 16);
  trav.for_each_traversable([&](const VoxelIndex& v) { voxels.push_back(v); });
  build(voxels, esdf);
}

void PathSearch::rebuild(std::span<const VoxelIndex> traversable, const Esdf* esdf) {
  std::vector<VoxelIndex> voxels(traversable.begin(), traversable.end());
  build(voxels, esdf);
}

bool PathSearch::update(const TraversabilityLayer& trav, const TraversableUpdate& update, const Esdf* esdf) {
  // Nothing to do when every listed voxel already has the right node status
  // (lists name voxels that "maybe changed").
  bool differs = false;
  for (const auto* list : {&update.became_traversable, &update.became_untraversable})
    for (const VoxelIndex& v : *list) differs = differs || (trav.is_traversable(v) != (node_of(v) >= 0));
  if (!differs) return false;
  const uint64_t before = version_;
  rebuild(trav, esdf);
  return version_ != before;
}

bool PathSearch::update_costs(const Esdf& esdf, const EsdfUpdate& update) {
  IndexBox box;
  for (const VoxelIndex& v : update.changed) {
    const int32_t n = node_of(v);
    if (n < 0) continue;
    const uint32_t mm = uint32_t(std::lround(
        1000.0 * config_.lambda_esdf_m * safety_penalty(esdf.distance_m(v), config_.d_safe_m)));
    if (mm != penalty_mm_[size_t(n)]) {
      penalty_mm_[size_t(n)] = mm;
      state_[size_t(n)].penalty = mm;
      box.extend(v);
    }
  }
  if (box.empty()) return false;
  record_change(box);
  return true;
}

void PathSearch::set_safety_penalty(int32_t node, double phi) {
  TRAVEXPLORER_ASSERT(node >= 0 && size_t(node) < voxels_.size(), "node out of range");
  TRAVEXPLORER_ASSERT(phi >= 0.0 && phi <= 1.0, "Phi must be in [0, 1]");
  const uint32_t mm = uint32_t(std::lround(1000.0 * config_.lambda_esdf_m * phi));
  if (mm == penalty_mm_[size_t(node)]) return;
  penalty_mm_[size_t(node)] = mm;
  state_[size_t(node)].penalty = mm;
  IndexBox box;
  box.extend(voxels_[size_t(node)]);
  record_change(box);
}

void PathSearch::record_change(const IndexBox& box) {
  ++version_;
  parents_valid_ = false;
  if (changes_.size() >= kMaxLoggedChanges) {
    oldest_logged_ = changes_.front().version;
    changes_.erase(changes_.begin());
  }
  changes_.push_back({version_, box});
}

std::optional<IndexBox> PathSearch::changed_since(uint64_t since) const {
  IndexBox box;
  if (since >= version_) return box;
  if (since < oldest_logged_) return std::nullopt;
  for (const Change& c : changes_)
    if (c.version > since) box.extend(c.box);
  return box;
}

void PathSearch::build(std::vector<VoxelIndex>& voxels, const Esdf* esdf) {
  std::sort(voxels.begin(), voxels.end(), xyz_less);
  voxels.erase(std::unique(voxels.begin(), voxels.end()), voxels.end());
  TRAVEXPLORER_ASSERT(voxels.size() < (size_t(1) << 31), "too many traversable voxels");
  std::vector<uint32_t> penalty(voxels.size(), 0);
  if (esdf != nullptr)
    for (size_t i = 0; i < voxels.size(); ++i)
      penalty[i] = uint32_t(std::lround(1000.0 * config_.lambda_esdf_m *
                                        safety_penalty(esdf->distance_m(voxels[i]), config_.d_safe_m)));
  // What changed: a merge walk over the old and new sorted node sets.
  IndexBox changed;
  {
    size_t a = 0, b = 0;
    while (a < voxels_.size() || b < voxels.size()) {
      if (b == voxels.size() || (a < voxels_.size() && xyz_less(voxels_[a], voxels[b]))) {
        changed.extend(voxels_[a++]);
      } else if (a == voxels_.size() || xyz_less(voxels[b], voxels_[a])) {
        changed.extend(voxels[b++]);
      } else {
        if (penalty_mm_[a] != penalty[b]) changed.extend(voxels[b]);
        ++a;
        ++b;
      }
    }
  }
  voxels_.swap(voxels);
  penalty_mm_.swap(penalty);
  const size_t n = voxels_.size();

  // Columns and their hash table.
  column_begin_.clear();
  for (size_t i = 0; i < n; ++i)
    if (i == 0 || voxels_[i].x != voxels_[i - 1].x || voxels_[i].y != voxels_[i - 1].y)
      column_begin_.push_back(uint32_t(i));
  const size_t num_columns = column_begin_.size();
  column_begin_.push_back(uint32_t(n));
  size_t capacity = 16;
  while (capacity < 2 * num_columns) capacity <<= 1;
  column_keys_.assign(capacity, 0);
  column_slots_.assign(capacity, -1);
  column_mask_ = capacity - 1;
  for (size_t c = 0; c < num_columns; ++c) {
    const VoxelIndex& v = voxels_[column_begin_[c]];
    const uint64_t key = column_key(v.x, v.y);
    uint64_t s = mix(key) & column_mask_;
    while (column_slots_[s] >= 0) s = (s + 1) & column_mask_;
    column_keys_[s] = key;
    column_slots_[s] = int32_t(c);
  }

  // CSR edges. A long step (beyond the 8-neighbourhood) is an edge only when
  // no two-step path through a common 8-neighbour column exists, i.e. exactly
  // where it bridges a gap; elsewhere the two short steps stand for it.
  edge_begin_.assign(n + 1, 0);
  edge_to_.clear();
  edge_len_mm_.clear();
  edge_to_.reserve(n * 9);
  edge_len_mm_.reserve(n * 9);
  const int32_t span = 2 * climb_voxels_ + 1;
  const int32_t climb = climb_voxels_;
  auto reachable_via = [&](const VoxelIndex& v, const Offset& via, int32_t zt) {
    const int32_t c = column_of(v.x + via.dx, v.y + via.dy);
    if (c < 0) return false;
    for (uint32_t j = column_begin_[size_t(c)]; j < column_begin_[size_t(c) + 1]; ++j) {
      const int32_t z = voxels_[j].z;
      if (std::abs(z - v.z) <= climb && std::abs(zt - z) <= climb) return true;
    }
    return false;
  };
  for (size_t i = 0; i < n; ++i) {
    edge_begin_[i] = uint32_t(edge_to_.size());
    const VoxelIndex& v = voxels_[i];
    for (size_t o = 0; o < offsets_.size(); ++o) {
      const int32_t c = column_of(v.x + offsets_[o].dx, v.y + offsets_[o].dy);
      if (c < 0) continue;
      for (uint32_t j = column_begin_[size_t(c)]; j < column_begin_[size_t(c) + 1]; ++j) {
        const int32_t dz = voxels_[j].z - v.z;
        if (dz < -climb) continue;
        if (dz > climb) break;
        bool covered = false;
        for (uint32_t k = via_begin_[o]; k < via_begin_[o + 1] && !covered; ++k)
          covered = reachable_via(v, via_[k], voxels_[j].z);
        if (covered) continue;
        edge_to_.push_back(j);
        edge_len_mm_.push_back(uint16_t(offset_len_mm_[o * size_t(span) + size_t(dz + climb)]));
      }
    }
  }
  edge_begin_[n] = uint32_t(edge_to_.size());

  state_.assign(n, NodeState{});
  for (size_t i = 0; i < n; ++i) state_[i].penalty = penalty_mm_[i];
  target_stamp_.assign(n, 0);
  generation_ = 0;
  source_ = -1;
  parents_valid_ = false;
  if (!changed.empty() || version_ == 0) record_change(changed);
}

int32_t PathSearch::column_of(int32_t x, int32_t y) const {
  if (column_slots_.empty()) return -1;
  const uint64_t key = column_key(x, y);
  uint64_t s = mix(key) & column_mask_;
  while (true) {
    const int32_t c = column_slots_[s];
    if (c < 0) return -1;
    if (column_keys_[s] == key) return c;
    s = (s + 1) & column_mask_;
  }
}

int32_t PathSearch::node_of(const VoxelIndex& v) const {
  const int32_t c = column_of(v.x, v.y);
  if (c < 0) return -1;
  for (uint32_t j = column_begin_[size_t(c)]; j < column_begin_[size_t(c) + 1]; ++j)
    if (voxels_[j].z == v.z) return int32_t(j);
  return -1;
}

int32_t PathSearch::snap(const VoxelIndex& v) const {
  const double reach = config_.snap_radius_m / geometry_.resolution_m();
  const int32_t R = int32_t(std::floor(reach + 1e-6));
  const double limit = reach * reach + 1e-6;
  int32_t best = -1;
  int64_t best_d2 = INT64_MAX;
  for (int32_t dy = -R; dy <= R; ++dy)
    for (int32_t dx = -R; dx <= R; ++dx) {
      if (double(dx * dx + dy * dy) > limit) continue;
      const int32_t c = column_of(v.x + dx, v.y + dy);
      if (c < 0) continue;
      for (uint32_t j = column_begin_[size_t(c)]; j < column_begin_[size_t(c) + 1]; ++j) {
        const int64_t d2 = (voxels_[j] - v).squared_norm();
        if (double(d2) <= limit && d2 < best_d2) {
          best_d2 = d2;
          best = int32_t(j);
        }
      }
    }
  return best;
}

int32_t PathSearch::snap_point(const Vec3& p) const {
  if (!p.allFinite()) return -1;
  return snap(geometry_.index_of(Vec3(p - Vec3(0, 0, 1e-3))));
}

uint32_t PathSearch::begin_search(int32_t source, std::span<const int32_t> targets) {
  if (generation_ >= (uint32_t(1) << 30)) {
    for (NodeState& st : state_) st.stamp = 0;
    std::fill(target_stamp_.begin(), target_stamp_.end(), 0);
    generation_ = 0;
  }
  ++generation_;
  stats_ = {};
  source_ = source;
  parents_valid_ = source >= 0;
  uint32_t remaining = 0;  // distinct valid targets
  for (int32_t t : targets)
    if (t >= 0 && target_stamp_[size_t(t)] != generation_) {
      target_stamp_[size_t(t)] = generation_;
      ++remaining;
    }
  return remaining;
}

const PathSearchStats& PathSearch::search(int32_t source, std::span<const int32_t> targets,
                                          std::span<uint32_t> costs_mm) {
  TRAVEXPLORER_ASSERT(costs_mm.size() == targets.size(), "one cost per target");
  uint32_t remaining = begin_search(source, targets);
  const uint32_t reached = 2 * generation_, settled = 2 * generation_ + 1;
  const bool all_nodes = targets.empty();
  if (source >= 0 && (remaining > 0 || all_nodes)) {
    state_[size_t(source)].dist = 0;
    state_[size_t(source)].parent = uint32_t(source);
    state_[size_t(source)].stamp = reached;
    buckets_[0].push_back(uint32_t(source));
    size_t queued = 1;
    for (uint32_t d = 0; queued > 0; ++d) {
      std::vector<uint32_t>& bucket = buckets_[d & bucket_mask_];
      while (!bucket.empty()) {
        const uint32_t u = bucket.back();
        bucket.pop_back();
        --queued;
        if (state_[u].stamp == settled) continue;
        state_[u].stamp = settled;
        ++stats_.settled;
        if (target_stamp_[u] == generation_) {
          ++stats_.targets_found;
          if (--remaining == 0 && !all_nodes) {
            queued = 0;
            break;
          }
        }
        for (uint32_t e = edge_begin_[u], end = edge_begin_[u + 1]; e < end; ++e) {
          const uint32_t v = edge_to_[e];
          const uint32_t nd = d + edge_len_mm_[e] + state_[v].penalty;
          if (state_[v].stamp < reached || (state_[v].stamp == reached && nd < state_[v].dist)) {
            state_[v].stamp = reached;
            state_[v].dist = nd;
            state_[v].parent = u;
            buckets_[nd & bucket_mask_].push_back(v);
            ++queued;
            ++stats_.relaxed;
          }
        }
      }
      if (d >= kInfiniteCostMm) break;
    }
    for (auto& b : buckets_) b.clear();
  }
  for (size_t i = 0; i < targets.size(); ++i) costs_mm[i] = settled_cost(targets[i]);
  return stats_;
}

const PathSearchStats& PathSearch::search_heap(int32_t source, std::span<const int32_t> targets,
                                               std::span<uint32_t> costs_mm) {
  TRAVEXPLORER_ASSERT(costs_mm.size() == targets.size(), "one cost per target");
  uint32_t remaining = begin_search(source, targets);
  const uint32_t reached = 2 * generation_, settled = 2 * generation_ + 1;
  const bool all_nodes = targets.empty();
  using Entry = std::pair<uint32_t, uint32_t>;  // (distance, node)
  std::priority_queue<Entry, std::vector<Entry>, std::greater<Entry>> queue(std::greater<Entry>{},
                                                                            std::move(heap_));
  if (source >= 0 && (remaining > 0 || all_nodes)) {
    state_[size_t(source)].dist = 0;
    state_[size_t(source)].parent = uint32_t(source);
    state_[size_t(source)].stamp = reached;
    queue.push({0, uint32_t(source)});
    while (!queue.empty()) {
      const auto [d, u] = queue.top();
      queue.pop();
      if (state_[u].stamp == settled) continue;
      state_[u].stamp = settled;
      ++stats_.settled;
      if (target_stamp_[u] == generation_) {
        ++stats_.targets_found;
        if (--remaining == 0 && !all_nodes) break;
      }
      for (uint32_t e = edge_begin_[u], end = edge_begin_[u + 1]; e < end; ++e) {
        const uint32_t v = edge_to_[e];
        const uint32_t nd = d + edge_len_mm_[e] + state_[v].penalty;
        if (state_[v].stamp < reached || (state_[v].stamp == reached && nd < state_[v].dist)) {
          state_[v].stamp = reached;
          state_[v].dist = nd;
          state_[v].parent = u;
          queue.push({nd, v});
          ++stats_.relaxed;
        }
      }
    }
  }
  // Keep the heap's buffer for the next call.
  while (!queue.empty()) queue.pop();
  struct Access : std::priority_queue<Entry, std::vector<Entry>, std::greater<Entry>> {
    static std::vector<Entry>& container(std::priority_queue<Entry, std::vector<Entry>, std::greater<Entry>>& q) {
      return q.*(&Access::c);
    }
  };
  heap_ = std::move(Access::container(queue));
  for (size_t i = 0; i < targets.size(); ++i) costs_mm[i] = settled_cost(targets[i]);
  return stats_;
}

uint32_t PathSearch::settled_cost(int32_t node) const {
  if (node < 0 || size_t(node) >= state_.size() || generation_ == 0) return kInfiniteCostMm;
  if (state_[size_t(node)].stamp != 2 * generation_ + 1) return kInfiniteCostMm;
  return std::min(state_[size_t(node)].dist, kInfiniteCostMm);
}

std::optional<VoxelPath> PathSearch::path(int32_t target) const {
  if (!parents_valid_ || settled_cost(target) >= kInfiniteCostMm) return std::nullopt;
  VoxelPath out;
  out.cost_mm = state_[size_t(target)].dist;
  for (uint32_t n = uint32_t(target);; n = state_[n].parent) {
    out.voxels.push_back(voxels_[n]);
    if (int32_t(n) == source_) break;
  }
  std::reverse(out.voxels.begin(), out.voxels.end());
  return out;
}

std::optional<VoxelPath> PathSearch::find_path(int32_t source, int32_t target) {
  if (source < 0 || target < 0) return std::nullopt;
  uint32_t cost = 0;
  const int32_t targets[1] = {target};
  search(source, targets, std::span<uint32_t>(&cost, 1));
  return path(target);
}

}  // namespace travexplorer
