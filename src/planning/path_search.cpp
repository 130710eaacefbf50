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

constexpr uint32_t kChunkBase = 8;  // smallest edge chunk
constexpr uint32_t kNoChunk = UINT32_MAX;
constexpr uint32_t kNoEntry = UINT32_MAX;

uint64_t tile_key(int32_t tx, int32_t ty) { return (uint64_t(uint32_t(tx)) << 32) | uint64_t(uint32_t(ty)); }

uint8_t size_class_of(size_t count) {
  uint8_t c = 0;
  while ((size_t(kChunkBase) << c) < count) ++c;
  return c;
}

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
    return bad("foothold_radius_m",
               "must be >= resolution " + num(resolution_m) + " (got " + num(foothold_radius_m) + ")");
  if (foothold_radius_m > 16 * resolution_m)
    return bad("foothold_radius_m", "must be <= 16 voxels (got " + num(foothold_radius_m) + ")");
  if (!(max_climb_m >= 0.0) || max_climb_m > 32 * resolution_m)
    return bad("max_climb_m", "must be in [0, 32 voxels] (got " + num(max_climb_m) + ")");
  if (!(lambda_esdf_m >= 0.0) || lambda_esdf_m > 10.0)
    return bad("lambda_esdf_m", "must be in [0, 10] (got " + num(lambda_esdf_m) + ")");
  if (!(d_safe_m > 0.0) || !std::isfinite(d_safe_m)) return bad("d_safe_m", "must be > 0 (got " + num(d_safe_m) + ")");
  if (!(snap_radius_m >= 0.0) || snap_radius_m > 64 * resolution_m)
    return bad("snap_radius_m", "must be in [0, 64 voxels] (got " + num(snap_radius_m) + ")");
  return std::nullopt;
}

PathSearch::PathSearch(const Config& config, const GridGeometry& geometry) : config_(config), geometry_(geometry) {
  if (Validation issue = config_.validate(geometry.resolution_m())) throw ConfigError(*issue);
  const double r = geometry_.resolution_m();
  climb_voxels_ = int32_t(std::floor(config_.max_climb_m / r + 1e-6));
  const double reach = config_.foothold_radius_m / r;
  const int32_t R = int32_t(std::floor(reach + 1e-6));
  reach_voxels_ = R;
  for (int32_t dy = -R; dy <= R; ++dy)
    for (int32_t dx = -R; dx <= R; ++dx)
      if ((dx != 0 || dy != 0) && double(dx * dx + dy * dy) <= reach * reach + 1e-6) offsets_.push_back({dx, dy});
  auto offset_index = [&](int32_t dx, int32_t dy) {
    for (size_t o = 0; o < offsets_.size(); ++o)
      if (offsets_[o].dx == dx && offsets_[o].dy == dy) return uint32_t(o);
    TRAVEXPLORER_ASSERT(false, "every 8-neighbour is an offset (foothold_radius_m >= resolution)");
    return uint32_t(0);
  };
  // Common 8-neighbours of (0, 0) and each long offset.
  via_begin_.push_back(0);
  for (const Offset& o : offsets_) {
    if (std::max(std::abs(o.dx), std::abs(o.dy)) >= 2)
      for (int32_t dy = -1; dy <= 1; ++dy)
        for (int32_t dx = -1; dx <= 1; ++dx)
          if ((dx != 0 || dy != 0) && std::abs(o.dx - dx) <= 1 && std::abs(o.dy - dy) <= 1)
            via_.push_back(offset_index(dx, dy));
    via_begin_.push_back(uint32_t(via_.size()));
  }
  const int32_t span = 2 * climb_voxels_ + 1;
  offset_len_mm_.resize(offsets_.size() * size_t(span));
  uint32_t max_len = 0;
  for (size_t o = 0; o < offsets_.size(); ++o)
    for (int32_t dz = -climb_voxels_; dz <= climb_voxels_; ++dz) {
      const double len =
          1000.0 * r * std::sqrt(double(offsets_[o].dx * offsets_[o].dx + offsets_[o].dy * offsets_[o].dy + dz * dz));
      const uint32_t mm = uint32_t(std::ceil(len - 1e-9));
      offset_len_mm_[o * size_t(span) + size_t(dz + climb_voxels_)] = mm;
      max_len = std::max(max_len, mm);
    }
  TRAVEXPLORER_ASSERT(max_len <= UINT16_MAX, "a step length fits 16 bits (<= 16 x 32 voxels)");
  const uint32_t max_edge = max_len + uint32_t(std::lround(1000.0 * config_.lambda_esdf_m));
  uint32_t buckets = 1;
  while (buckets <= max_edge) buckets <<= 1;
  bucket_head_.assign(buckets, kNoEntry);
  bucket_mask_ = buckets - 1;
  queue_.resize(4096);
  free_chunks_.resize(size_t(size_class_of(offsets_.size() * size_t(span))) + 1);
  window_heads_.resize(offsets_.size());
  scratch_edges_.reserve(offsets_.size() * size_t(span));
  tile_keys_.assign(16, 0);
  tile_ids_.assign(16, -1);
  tile_mask_ = 15;
}

void PathSearch::rebuild(const TraversabilityLayer& trav, const Esdf* esdf) {
  std::vector<VoxelIndex> voxels;
  voxels.reserve(live_nodes_ + 16);
  trav.for_each_traversable([&](const VoxelIndex& v) { voxels.push_back(v); });
  build(voxels, esdf);
}

void PathSearch::rebuild(std::span<const VoxelIndex> traversable, const Esdf* esdf) {
  std::vector<VoxelIndex> voxels(traversable.begin(), traversable.end());
  build(voxels, esdf);
}

uint32_t PathSearch::penalty_of(const VoxelIndex& v, const Esdf* esdf) const {
  if (esdf == nullptr) return 0;
  return uint32_t(std::lround(1000.0 * config_.lambda_esdf_m * safety_penalty(esdf->distance_m(v), config_.d_safe_m)));
}

bool PathSearch::update(const TraversabilityLayer& trav, const TraversableUpdate& update, const Esdf* esdf) {
  // The lists name voxels that "maybe changed": the layer is the truth.
  IndexBox box;
  for (const auto* list : {&update.became_untraversable, &update.became_traversable})
    for (const VoxelIndex& v : *list) {
      const int32_t n = node_of(v);
      const bool want = trav.is_traversable(v);
      if (want == (n >= 0)) continue;
      if (want) {
        add_node(v, penalty_of(v, esdf));
      } else {
        remove_node(n);
      }
      box.extend(v);
      mark_dependents(v);
    }
  return finish_update(box);
}

bool PathSearch::update(std::span<const VoxelIndex> added, std::span<const VoxelIndex> removed, const Esdf* esdf) {
  IndexBox box;
  for (const VoxelIndex& v : removed) {
    const int32_t n = node_of(v);
    if (n < 0) continue;
    remove_node(n);
    box.extend(v);
    mark_dependents(v);
  }
  for (const VoxelIndex& v : added) {
    if (node_of(v) >= 0) continue;
    add_node(v, penalty_of(v, esdf));
    box.extend(v);
    mark_dependents(v);
  }
  return finish_update(box);
}

bool PathSearch::finish_update(const IndexBox& box) {
  if (box.empty()) return false;
  for (int32_t n : dirty_)
    if (adj_[size_t(n)].live) compute_edges(n);  // a dirty node may have been removed later
  dirty_.clear();
  record_change(box.expanded(1, 1, climb_voxels_));
  return true;
}

void PathSearch::mark_dependents(const VoxelIndex& v) {
  // u's edge list depends on v when v is a step target of u or a via of one
  // of u's long steps: both put v at a step offset of u within the climb.
  // v itself (when live) is in its own column at dz = 0.
  if (dirty_.empty()) {
    if (++dirty_generation_ == 0) {
      std::fill(dirty_stamp_.begin(), dirty_stamp_.end(), 0);
      dirty_generation_ = 1;
    }
  }
  auto mark_column = [&](int32_t head) {
    for (int32_t j = head; j >= 0; j = next_in_column_[size_t(j)]) {
      const int32_t dz = voxels_[size_t(j)].z - v.z;
      if (dz < -climb_voxels_) continue;
      if (dz > climb_voxels_) break;
      if (dirty_stamp_[size_t(j)] != dirty_generation_) {
        dirty_stamp_[size_t(j)] = dirty_generation_;
        dirty_.push_back(j);
      }
    }
  };
  mark_column(column_head(v.x, v.y));
  gather_window(v.x, v.y);
  for (int32_t head : window_heads_) mark_column(head);
}

int32_t PathSearch::add_node(const VoxelIndex& v, uint32_t penalty_mm) {
  int32_t id;
  if (!free_ids_.empty()) {
    id = free_ids_.back();
    free_ids_.pop_back();
  } else {
    TRAVEXPLORER_ASSERT(voxels_.size() < (size_t(1) << 31) - 1, "too many traversable voxels");
    id = int32_t(voxels_.size());
    voxels_.emplace_back();
    next_in_column_.push_back(-1);
    adj_.emplace_back();
    penalty_mm_.push_back(0);
    state_.emplace_back();
    target_stamp_.push_back(0);
    dirty_stamp_.push_back(0);
  }
  const size_t i = size_t(id);
  voxels_[i] = v;
  penalty_mm_[i] = penalty_mm;
  state_[i] = NodeState{};
  state_[i].penalty = penalty_mm;
  target_stamp_[i] = 0;
  dirty_stamp_[i] = 0;
  adj_[i] = Adjacency{};
  adj_[i].live = true;
  adj_[i].begin = kNoChunk;  // compute_edges() allocates (the node is marked dirty)
  ++live_nodes_;
  // Link into the z-sorted column list.
  int32_t* head_ref = column_head_ref(v.x, v.y);
  if (head_ref == nullptr || *head_ref < 0) {
    next_in_column_[i] = -1;
    column_insert(v.x, v.y, id);
  } else {
    int32_t& head = *head_ref;
    if (voxels_[size_t(head)].z > v.z) {
      next_in_column_[i] = head;
      head = id;
    } else {
      int32_t p = head;
      while (next_in_column_[size_t(p)] >= 0 && voxels_[size_t(next_in_column_[size_t(p)])].z < v.z)
        p = next_in_column_[size_t(p)];
      next_in_column_[i] = next_in_column_[size_t(p)];
      next_in_column_[size_t(p)] = id;
    }
  }
  parents_valid_ = false;
  return id;
}

void PathSearch::remove_node(int32_t node) {
  TRAVEXPLORER_ASSERT(is_node(node), "remove_node of a free id");
  const size_t i = size_t(node);
  const VoxelIndex v = voxels_[i];
  int32_t* head_ref = column_head_ref(v.x, v.y);
  TRAVEXPLORER_ASSERT(head_ref != nullptr && *head_ref >= 0, "a live node has a column");
  int32_t& head = *head_ref;
  if (head == node) {
    if (next_in_column_[i] < 0) {
      column_erase(v.x, v.y);
    } else {
      head = next_in_column_[i];
    }
  } else {
    int32_t p = head;
    while (next_in_column_[size_t(p)] != node) p = next_in_column_[size_t(p)];
    next_in_column_[size_t(p)] = next_in_column_[i];
  }
  next_in_column_[i] = -1;
  Adjacency& a = adj_[i];
  if (a.begin != kNoChunk) free_chunks_[a.size_class].push_back(a.begin);
  live_edges_ -= a.count;
  a = Adjacency{};
  penalty_mm_[i] = 0;
  state_[i] = NodeState{};
  target_stamp_[i] = 0;
  free_ids_.push_back(node);
  --live_nodes_;
  parents_valid_ = false;
}

uint32_t PathSearch::alloc_chunk(uint8_t size_class) {
  std::vector<uint32_t>& free = free_chunks_[size_class];
  if (!free.empty()) {
    const uint32_t begin = free.back();
    free.pop_back();
    return begin;
  }
  const size_t begin = edges_.size();
  TRAVEXPLORER_ASSERT(begin + (size_t(kChunkBase) << size_class) < (size_t(1) << 32), "edge pool overflow");
  edges_.resize(begin + (size_t(kChunkBase) << size_class));
  return uint32_t(begin);
}

void PathSearch::compute_edges(int32_t node) {
  gather_edges(node);
  Adjacency& a = adj_[size_t(node)];
  if (a.begin == kNoChunk || scratch_edges_.size() > (size_t(kChunkBase) << a.size_class)) {
    if (a.begin != kNoChunk) free_chunks_[a.size_class].push_back(a.begin);
    a.size_class = size_class_of(scratch_edges_.size());
    a.begin = alloc_chunk(a.size_class);
  }
  live_edges_ = live_edges_ - a.count + scratch_edges_.size();
  a.count = uint16_t(scratch_edges_.size());
  std::copy(scratch_edges_.begin(), scratch_edges_.end(), edges_.begin() + a.begin);
}

void PathSearch::gather_edges(int32_t node) {
  // A long step (beyond the 8-neighbourhood) is an edge only when no two-step
  // path through a common 8-neighbour column exists, i.e. exactly where it
  // bridges a gap; elsewhere the two short steps stand for it.
  const VoxelIndex v = voxels_[size_t(node)];
  const int32_t climb = climb_voxels_;
  const size_t span = 2 * size_t(climb) + 1;
  gather_window(v.x, v.y);
  scratch_edges_.clear();
  for (size_t o = 0; o < offsets_.size(); ++o) {
    for (int32_t j = window_heads_[o]; j >= 0; j = next_in_column_[size_t(j)]) {
      const int32_t zt = voxels_[size_t(j)].z;
      const int32_t dz = zt - v.z;
      if (dz < -climb) continue;
      if (dz > climb) break;
      bool covered = false;
      for (uint32_t k = via_begin_[o]; k < via_begin_[o + 1] && !covered; ++k)
        for (int32_t w = window_heads_[via_[k]]; w >= 0 && !covered; w = next_in_column_[size_t(w)]) {
          const int32_t z = voxels_[size_t(w)].z;
          covered = std::abs(z - v.z) <= climb && std::abs(zt - z) <= climb;
        }
      if (covered) continue;
      scratch_edges_.push_back({uint32_t(j), uint16_t(offset_len_mm_[o * span + size_t(dz + climb)])});
    }
  }
}

bool PathSearch::update_costs(const Esdf& esdf, const EsdfUpdate& update) {
  IndexBox box;
  for (const VoxelIndex& v : update.changed) {
    const int32_t n = node_of(v);
    if (n < 0) continue;
    const uint32_t mm = penalty_of(v, &esdf);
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
  TRAVEXPLORER_ASSERT(is_node(node), "node out of range");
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
  for (size_t i = 0; i < voxels.size(); ++i) penalty[i] = penalty_of(voxels[i], esdf);
  // What changed: a merge walk over the old (sorted here) and new node sets.
  IndexBox structural, recosted;
  {
    std::vector<std::pair<VoxelIndex, uint32_t>> old;
    old.reserve(live_nodes_);
    for (size_t i = 0; i < adj_.size(); ++i)
      if (adj_[i].live) old.emplace_back(voxels_[i], penalty_mm_[i]);
    std::sort(old.begin(), old.end(), [](const auto& a, const auto& b) { return xyz_less(a.first, b.first); });
    size_t a = 0, b = 0;
    while (a < old.size() || b < voxels.size()) {
      if (b == voxels.size() || (a < old.size() && xyz_less(old[a].first, voxels[b]))) {
        structural.extend(old[a++].first);
      } else if (a == old.size() || xyz_less(voxels[b], old[a].first)) {
        structural.extend(voxels[b++]);
      } else {
        if (old[a].second != penalty[b]) recosted.extend(voxels[b]);
        ++a;
        ++b;
      }
    }
  }
  const size_t n = voxels.size();
  voxels_.swap(voxels);
  penalty_mm_.swap(penalty);
  next_in_column_.assign(n, -1);
  adj_.assign(n, Adjacency{});
  free_ids_.clear();
  for (auto& f : free_chunks_) f.clear();
  live_nodes_ = n;
  live_edges_ = 0;
  // Columns: nodes of a column are consecutive, z ascending.
  tiles_.clear();
  free_tiles_.clear();
  std::fill(tile_ids_.begin(), tile_ids_.end(), -1);
  num_tiles_ = 0;
  for (size_t i = 0; i < n; ++i) {
    adj_[i].live = true;
    if (i == 0 || voxels_[i].x != voxels_[i - 1].x || voxels_[i].y != voxels_[i - 1].y) {
      column_insert(voxels_[i].x, voxels_[i].y, int32_t(i));
    } else {
      next_in_column_[i - 1] = int32_t(i);
    }
  }
  // Edges, chunk after chunk in id order (a CSR with padded rows).
  // The pool's size is known after one counting pass, so it is allocated once.
  edges_.clear();
  size_t pool = 0;
  for (size_t i = 0; i < n; ++i) {
    gather_edges(int32_t(i));
    pool += size_t(kChunkBase) << size_class_of(scratch_edges_.size());
  }
  edges_.reserve(pool);
  for (size_t i = 0; i < n; ++i) {
    adj_[i].begin = kNoChunk;
    compute_edges(int32_t(i));
  }

  state_.assign(n, NodeState{});
  for (size_t i = 0; i < n; ++i) state_[i].penalty = penalty_mm_[i];
  target_stamp_.assign(n, 0);
  dirty_stamp_.assign(n, 0);
  dirty_generation_ = 0;
  dirty_.clear();
  generation_ = 0;
  source_ = -1;
  parents_valid_ = false;
  tree_ = Tree{};
  settle_log_.clear();
  IndexBox changed = structural.expanded(1, 1, climb_voxels_);
  changed.extend(recosted);
  if (!changed.empty() || version_ == 0) record_change(changed);
}

int32_t PathSearch::tile_of(int32_t tx, int32_t ty) const {
  const uint64_t key = tile_key(tx, ty);
  for (uint64_t s = mix(key) & tile_mask_;; s = (s + 1) & tile_mask_) {
    const int32_t t = tile_ids_[s];
    if (t < 0 || tile_keys_[s] == key) return t;
  }
}

int32_t* PathSearch::column_head_ref(int32_t x, int32_t y) {
  const int32_t t = tile_of(x >> kTileBits, y >> kTileBits);
  return t < 0 ? nullptr : &tiles_[size_t(t)].heads[size_t(((y & kTileMask) << kTileBits) | (x & kTileMask))];
}

void PathSearch::gather_window(int32_t x, int32_t y) {
  // The (at most a few) tiles under the window, looked up once each.
  const int32_t R = reach_voxels_;
  const int32_t tx0 = (x - R) >> kTileBits, ty0 = (y - R) >> kTileBits;
  const int32_t nx = ((x + R) >> kTileBits) - tx0 + 1, ny = ((y + R) >> kTileBits) - ty0 + 1;
  window_tiles_.resize(size_t(nx) * size_t(ny));
  for (int32_t ty = 0; ty < ny; ++ty)
    for (int32_t tx = 0; tx < nx; ++tx)
      window_tiles_[size_t(ty) * size_t(nx) + size_t(tx)] = tile_of(tx0 + tx, ty0 + ty);
  for (size_t o = 0; o < offsets_.size(); ++o) {
    const int32_t cx = x + offsets_[o].dx, cy = y + offsets_[o].dy;
    const int32_t wy = (cy >> kTileBits) - ty0, wx = (cx >> kTileBits) - tx0;  // inside the window
    const int32_t t = window_tiles_[size_t(wy) * size_t(nx) + size_t(wx)];
    window_heads_[o] = t < 0 ? -1 : tiles_[size_t(t)].heads[size_t(((cy & kTileMask) << kTileBits) | (cx & kTileMask))];
  }
}

void PathSearch::column_insert(int32_t x, int32_t y, int32_t head) {
  const int32_t tx = x >> kTileBits, ty = y >> kTileBits;
  int32_t t = tile_of(tx, ty);
  if (t < 0) {
    if (2 * (num_tiles_ + 1) > tile_ids_.size()) {
      // Grow the tile table (doubling) and re-insert.
      std::vector<uint64_t> keys(2 * tile_ids_.size(), 0);
      std::vector<int32_t> ids(2 * tile_ids_.size(), -1);
      keys.swap(tile_keys_);
      ids.swap(tile_ids_);
      tile_mask_ = tile_ids_.size() - 1;
      for (size_t s = 0; s < ids.size(); ++s) {
        if (ids[s] < 0) continue;
        uint64_t u = mix(keys[s]) & tile_mask_;
        while (tile_ids_[u] >= 0) u = (u + 1) & tile_mask_;
        tile_keys_[u] = keys[s];
        tile_ids_[u] = ids[s];
      }
    }
    if (!free_tiles_.empty()) {
      t = free_tiles_.back();
      free_tiles_.pop_back();
    } else {
      t = int32_t(tiles_.size());
      tiles_.emplace_back();
    }
    Tile& tile = tiles_[size_t(t)];
    std::fill(std::begin(tile.heads), std::end(tile.heads), -1);
    tile.columns = 0;
    const uint64_t key = tile_key(tx, ty);
    uint64_t s = mix(key) & tile_mask_;
    while (tile_ids_[s] >= 0) s = (s + 1) & tile_mask_;
    tile_keys_[s] = key;
    tile_ids_[s] = t;
    ++num_tiles_;
  }
  Tile& tile = tiles_[size_t(t)];
  int32_t& h = tile.heads[size_t(((y & kTileMask) << kTileBits) | (x & kTileMask))];
  TRAVEXPLORER_ASSERT(h < 0, "column_insert of an existing column");
  h = head;
  ++tile.columns;
}

void PathSearch::column_erase(int32_t x, int32_t y) {
  const uint64_t key = tile_key(x >> kTileBits, y >> kTileBits);
  uint64_t slot = mix(key) & tile_mask_;
  while (tile_keys_[slot] != key || tile_ids_[slot] < 0) slot = (slot + 1) & tile_mask_;
  const int32_t t = tile_ids_[slot];
  Tile& tile = tiles_[size_t(t)];
  tile.heads[size_t(((y & kTileMask) << kTileBits) | (x & kTileMask))] = -1;
  if (--tile.columns > 0) return;
  free_tiles_.push_back(t);
  --num_tiles_;
  // Backward-shift deletion keeps every probe chain unbroken.
  size_t hole = slot;
  for (size_t j = (hole + 1) & tile_mask_; tile_ids_[j] >= 0; j = (j + 1) & tile_mask_) {
    const size_t home = mix(tile_keys_[j]) & tile_mask_;
    // The entry at j may move to the hole when its home is not in (hole, j].
    const bool stays = hole < j ? (home > hole && home <= j) : (home > hole || home <= j);
    if (stays) continue;
    tile_keys_[hole] = tile_keys_[j];
    tile_ids_[hole] = tile_ids_[j];
    hole = j;
  }
  tile_ids_[hole] = -1;
}

int32_t PathSearch::node_of(const VoxelIndex& v) const {
  for (int32_t j = column_head(v.x, v.y); j >= 0; j = next_in_column_[size_t(j)]) {
    const int32_t z = voxels_[size_t(j)].z;
    if (z == v.z) return j;
    if (z > v.z) break;
  }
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
      for (int32_t j = column_head(v.x + dx, v.y + dy); j >= 0; j = next_in_column_[size_t(j)]) {
        const int64_t d2 = (voxels_[size_t(j)] - v).squared_norm();
        if (double(d2) <= limit && d2 < best_d2) {
          best_d2 = d2;
          best = j;
        }
      }
    }
  return best;
}

int32_t PathSearch::snap_point(const Vec3& p) const {
  if (!p.allFinite()) return -1;
  return snap(geometry_.index_of(Vec3(p - Vec3(0, 0, 1e-3))));
}

void PathSearch::begin_search(int32_t source) {
  if (generation_ >= (uint32_t(1) << 30)) {
    for (NodeState& st : state_) st.stamp = 0;
    generation_ = 0;
  }
  ++generation_;
  TRAVEXPLORER_ASSERT(source < 0 || is_node(source), "search source must be -1 or a live node id");
  source_ = source;
  parents_valid_ = source >= 0;
  tree_ = Tree{};
  settle_log_.clear();
}

void PathSearch::begin_tree(int32_t source) {
  begin_search(source);
  if (source < 0) return;
  std::fill(bucket_head_.begin(), bucket_head_.end(), kNoEntry);
  state_[size_t(source)].dist = 0;
  state_[size_t(source)].parent = uint32_t(source);
  state_[size_t(source)].stamp = 2 * generation_;  // reached
  push_entry(0, uint32_t(source));
  tree_.queued = 1;
  tree_.resumable = true;
}

uint32_t PathSearch::stamp_targets(std::span<const int32_t> targets) {
  if (++target_generation_ == 0) {
    std::fill(target_stamp_.begin(), target_stamp_.end(), 0);
    target_generation_ = 1;
  }
  uint32_t distinct = 0;  // distinct valid targets (free ids count as no node)
  for (int32_t t : targets)
    if (is_node(t) && target_stamp_[size_t(t)] != target_generation_) {
      target_stamp_[size_t(t)] = target_generation_;
      ++distinct;
    }
  return distinct;
}

void PathSearch::push_entry(uint32_t bucket, uint32_t node) {
  uint32_t idx = tree_.free_entry;
  if (idx != kNoEntry) {
    tree_.free_entry = queue_[idx].next;
  } else {
    if (tree_.used == queue_.size()) queue_.resize(2 * queue_.size());
    idx = tree_.used++;
  }
  queue_[idx] = {node, bucket_head_[bucket]};
  bucket_head_[bucket] = idx;
}

const PathSearchStats& PathSearch::search(int32_t source, std::span<const int32_t> targets,
                                          std::span<uint32_t> costs_mm, SearchStop* stop) {
  TRAVEXPLORER_ASSERT(costs_mm.size() == targets.size(), "one cost per target");
  TRAVEXPLORER_ASSERT(source < 0 || is_node(source), "search source must be -1 or a live node id");
  stats_ = {};
  // The tree of the last search grows on when it has the same source and the
  // graph has not changed since (parents_valid_ is cleared by every change).
  if (source >= 0 && parents_valid_ && tree_.resumable && source == source_) {
    stats_.resumed = true;
  } else {
    begin_tree(source);
  }
  uint32_t remaining = stamp_targets(targets);
  const bool all_nodes = targets.empty();
  // Targets settled beyond a stop's cost level are reported as unreachable,
  // as a search from scratch would leave them.
  uint32_t report_limit = kInfiniteCostMm;
  if (source >= 0 && (remaining > 0 || all_nodes)) {
    // Replays what the tree has settled, in its settling order, with the
    // same target bookkeeping and level-end stop tests as the growth below.
    bool ask_stop = false;  // a target was settled since stop->done() was last asked
    bool finished = false;
    uint32_t level = 0;
    for (const uint32_t u : settle_log_) {
      const uint32_t d = state_[u].dist;
      if (d != level) {
        if (ask_stop && stop->done()) {
          report_limit = level;
          finished = true;
          break;
        }
        ask_stop = false;
        level = d;
      }
      if (target_stamp_[u] != target_generation_) continue;
      ++stats_.targets_found;
      if (--remaining == 0 && !all_nodes) {
        finished = true;
        break;
      }
      if (stop != nullptr) {
        stop->settled(int32_t(u), d);
        ask_stop = true;
      }
    }
    if (!finished) grow(remaining, all_nodes, stop, ask_stop, report_limit);
  }
  for (size_t i = 0; i < targets.size(); ++i) {
    const uint32_t c = settled_cost(targets[i]);
    costs_mm[i] = c <= report_limit ? c : kInfiniteCostMm;
  }
  return stats_;
}

void PathSearch::grow(uint32_t remaining, bool all_nodes, SearchStop* stop, bool ask_stop, uint32_t& report_limit) {
  const uint32_t reached = 2 * generation_, settled = 2 * generation_ + 1;
  if (tree_.complete) {
    // Every reachable node is settled; the last level's stop test is due.
    if (ask_stop && stop->done()) report_limit = tree_.level;
    return;
  }
  for (uint32_t d = tree_.level;; ++d) {
    tree_.level = d;
    if (tree_.queued == 0) break;
    uint32_t& head = bucket_head_[d & bucket_mask_];
    while (head != kNoEntry) {
      const uint32_t idx = head;
      const uint32_t u = queue_[idx].node;
      head = queue_[idx].next;
      queue_[idx].next = tree_.free_entry;
      tree_.free_entry = idx;
      --tree_.queued;
      // The bucket's list is only consumed here (every push lands in a later
      // bucket), so the next pops are known: fetch the edges of the next
      // node (its adjacency was fetched one pop ago) and the adjacency and
      // state of the one after.
      if (head != kNoEntry) {
        const QueueEntry& next = queue_[head];
        __builtin_prefetch(edges_.data() + adj_[next.node].begin);
        if (next.next != kNoEntry) {
          const uint32_t after = queue_[next.next].node;
          __builtin_prefetch(&adj_[after]);
          __builtin_prefetch(&state_[after]);
        }
      }
      if (state_[u].stamp == settled) continue;
      state_[u].stamp = settled;
      settle_log_.push_back(u);
      ++stats_.settled;
      const Adjacency& a = adj_[u];
      for (const Edge *e = edges_.data() + a.begin, *end = e + a.count; e < end; ++e) {
        const uint32_t v = e->to;
        const uint32_t nd = d + e->len_mm + state_[v].penalty;
        if (state_[v].stamp < reached || (state_[v].stamp == reached && nd < state_[v].dist)) {
          state_[v].stamp = reached;
          state_[v].dist = nd;
          state_[v].parent = u;
          push_entry(nd & bucket_mask_, v);
          ++tree_.queued;
          ++stats_.relaxed;
        }
      }
      if (target_stamp_[u] == target_generation_) {
        ++stats_.targets_found;
        if (--remaining == 0 && !all_nodes) return;  // the tree resumes inside level d
        if (stop != nullptr) {
          stop->settled(int32_t(u), d);
          ask_stop = true;
        }
      }
    }
    // Every node at cost d is settled now (edges cost > 0 and the ring is
    // longer than any edge), so a stop here loses no tie at cost d; the tree
    // resumes at level d, whose bucket is empty, and asks again.
    if (ask_stop && stop->done()) {
      report_limit = d;
      return;
    }
    ask_stop = false;
    if (d >= kInfiniteCostMm) break;
  }
  tree_.complete = true;
}

const PathSearchStats& PathSearch::search_heap(int32_t source, std::span<const int32_t> targets,
                                               std::span<uint32_t> costs_mm) {
  TRAVEXPLORER_ASSERT(costs_mm.size() == targets.size(), "one cost per target");
  stats_ = {};
  begin_search(source);  // a generation, but no tree: the next search starts again
  uint32_t remaining = stamp_targets(targets);
  const uint32_t reached = 2 * generation_, settled = 2 * generation_ + 1;
  const bool all_nodes = targets.empty();
  using Entry = std::pair<uint32_t, uint32_t>;  // (distance, node)
  using MinHeap = std::priority_queue<Entry, std::vector<Entry>, std::greater<>>;
  MinHeap queue(std::greater<>{}, std::move(heap_));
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
      if (target_stamp_[u] == target_generation_) {
        ++stats_.targets_found;
        if (--remaining == 0 && !all_nodes) break;
      }
      const Adjacency& a = adj_[u];
      for (const Edge *e = edges_.data() + a.begin, *end = e + a.count; e < end; ++e) {
        const uint32_t v = e->to;
        const uint32_t nd = d + e->len_mm + state_[v].penalty;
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
  struct Access : MinHeap {
    static std::vector<Entry>& container(MinHeap& q) { return q.*(&Access::c); }
  };
  heap_ = std::move(Access::container(queue));
  for (size_t i = 0; i < targets.size(); ++i) costs_mm[i] = settled_cost(targets[i]);
  return stats_;
}

void PathSearch::clear_search() {
  tree_ = Tree{};
  settle_log_.clear();
  parents_valid_ = false;
}

uint32_t PathSearch::settled_cost(int32_t node) const {
  if (node < 0 || size_t(node) >= state_.size() || generation_ == 0) return kInfiniteCostMm;
  if (state_[size_t(node)].stamp != 2 * generation_ + 1) return kInfiniteCostMm;
  return std::min(state_[size_t(node)].dist, kInfiniteCostMm);
}

bool PathSearch::path(int32_t target, VoxelPath& out) const {
  out.voxels.clear();
  out.cost_mm = 0;
  if (!parents_valid_ || settled_cost(target) >= kInfiniteCostMm) return false;
  out.cost_mm = state_[size_t(target)].dist;
  for (uint32_t n = uint32_t(target);; n = state_[n].parent) {
    out.voxels.push_back(voxels_[n]);
    if (int32_t(n) == source_) break;
  }
  std::reverse(out.voxels.begin(), out.voxels.end());
  return true;
}

std::optional<VoxelPath> PathSearch::path(int32_t target) const {
  VoxelPath out;
  if (!path(target, out)) return std::nullopt;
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
