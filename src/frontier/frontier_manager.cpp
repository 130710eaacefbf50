#include "travexplorer/frontier/frontier_manager.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <memory>
#include <string>
#include <Eigen/Eigenvalues>

#include "travexplorer/frontier/baseline_frontiers.hpp"
#include "travexplorer/map/voxel_map.hpp"

namespace travexplorer {
namespace {

constexpr uint32_t kDead = std::numeric_limits<uint32_t>::max();
constexpr VoxelIndex kN4[4] = {{1, 0, 0}, {-1, 0, 0}, {0, 1, 0}, {0, -1, 0}};

std::string got(double v) { return " (got " + std::to_string(v) + ")"; }
std::string got(int v) { return " (got " + std::to_string(v) + ")"; }

/// Direct-mapped block index -> data pointer cache (8x8x8 slots by the low
/// bits of the block coordinates, so the blocks of any 64-voxel cube never
/// collide). Entries for missing blocks must be forgotten when one is allocated.
template <typename T>
class DirectCache {
 public:
  DirectCache() { reset(); }
  void reset() { keys_.fill(~uint64_t(0)); }
  template <typename Grid>
  T* word(Grid& grid, const VoxelIndex& v) {
    const VoxelIndex b{v.x >> 3, v.y >> 3, v.z >> 3};
    const size_t slot = size_t(b.x & 7) | (size_t(b.y & 7) << 3) | (size_t(b.z & 7) << 6);
    const uint64_t key = pack_index(b);
    if (keys_[slot] != key) {
      auto* blk = grid.find_block(b);
      keys_[slot] = key;
      data_[slot] = blk ? blk->data.data() : nullptr;
    }
    return data_[slot] ? data_[slot] + ((v.x & 7) | ((v.y & 7) << 3) | ((v.z & 7) << 6)) : nullptr;
  }
  void forget(const VoxelIndex& v) {
    const VoxelIndex b{v.x >> 3, v.y >> 3, v.z >> 3};
    keys_[size_t(b.x & 7) | (size_t(b.y & 7) << 3) | (size_t(b.z & 7) << 6)] = ~uint64_t(0);
  }

 private:
  std::array<uint64_t, 512> keys_;
  std::array<T*, 512> data_{};
};

/// Reads the traversable bit of the layer through a DirectCache.
class TravReader {
 public:
  explicit TravReader(const TraversabilityLayer& trav) : grid_(trav.flags()) {}
  bool operator()(const VoxelIndex& v) {
    const uint8_t* w = cache_.word(grid_, v);
    return w != nullptr && (*w & TraversabilityLayer::kTraversable);
  }
  /// v in M_m (traversable, or a candidate removed by inflation): known ground.
  bool known(const VoxelIndex& v) {
    const uint8_t* w = cache_.word(grid_, v);
    return w != nullptr && (*w & (TraversabilityLayer::kTraversable | TraversabilityLayer::kCandidate));
  }

 private:
  const BlockGrid<uint8_t>& grid_;
  DirectCache<const uint8_t> cache_;
};

bool candidate_rule(TravReader& trav, const VoxelIndex& v, int headroom, int column) {
  if (!trav(v)) return false;
  for (int d = 1; d <= headroom; ++d)
    if (trav({v.x, v.y, v.z + d})) return false;  // condition (1): headroom
  // Condition (2): an open 4-neighbour column, one holding no voxel of M_m.
  // Inflated voxels are known ground (in M_m, removed from M_trav by Eq. 1),
  // so the edge of the inflation band along a wall is not a frontier.
  for (const VoxelIndex& n : kN4) {
    bool known_column = false;
    for (int dz = -column; dz <= column && !known_column; ++dz)
      known_column = trav.known({v.x + n.x, v.y + n.y, v.z + dz});
    if (!known_column) return true;
  }
  return false;
}

uint64_t hash_cells(std::span<const VoxelIndex> cells) {
  uint64_t h = 0xCBF29CE484222325ull ^ cells.size();
  for (const VoxelIndex& c : cells) h = (h ^ hash_index(c)) * 0x100000001B3ull;
  return h;
}

}  // namespace

const char* to_string(FrontierMode mode) {
  switch (mode) {
    case FrontierMode::Traversable: return "traversable";
    case FrontierMode::Projected2D: return "projected2d";
    case FrontierMode::Unconstrained3D: return "unconstrained3d";
  }
  return "?";
}
const char* to_string(FrontierSource source) {
  switch (source) {
    case FrontierSource::Geometric: return "geometric";
    case FrontierSource::Semantic: return "semantic";
  }
  return "?";
}
/// The cell grid's block cache (see DirectCache).
struct FrontierManager::BlockCache : DirectCache<uint32_t> {};

Validation ActivePerceptionConfig::validate() const {
  auto bad = [](const char* f, const std::string& m) { return ConfigIssue{std::string("ActivePerception.") + f, m}; };
  if (!std::isfinite(d_blind_m) || d_blind_m < 0.0) return bad("d_blind_m", "must be finite and >= 0" + got(d_blind_m));
  if (n_down < 0) return bad("n_down", "must be >= 0" + got(n_down));
  if (!std::isfinite(vg_depth_m) || vg_depth_m < 0.0)
    return bad("vg_depth_m", "must be finite and >= 0" + got(vg_depth_m));
  if (!std::isfinite(vg_forward_m) || vg_forward_m <= 0.0)
    return bad("vg_forward_m", "must be finite and > 0" + got(vg_forward_m));
  if (!std::isfinite(look_down_pitch_rad) || std::abs(look_down_pitch_rad) > M_PI / 2)
    return bad("look_down_pitch_rad", "must be finite and in [-pi/2, pi/2]" + got(look_down_pitch_rad));
  if (!std::isfinite(default_pitch_rad) || std::abs(default_pitch_rad) > M_PI / 2)
    return bad("default_pitch_rad", "must be finite and in [-pi/2, pi/2]" + got(default_pitch_rad));
  if (!(look_down_pitch_rad > default_pitch_rad))
    return bad("look_down_pitch_rad", "must be > default_pitch_rad" + got(look_down_pitch_rad));
  if (!std::isfinite(descend_rate_m) || descend_rate_m <= 0.0)
    return bad("descend_rate_m", "must be finite and > 0" + got(descend_rate_m));
  return std::nullopt;
}

Validation FrontierConfig::validate(double resolution_m) const {
  auto bad = [](const std::string& f, const std::string& m) { return ConfigIssue{"FrontierManager." + f, m}; };
  if (!(resolution_m > 0.0) || !std::isfinite(resolution_m))
    return bad("resolution_m", "must be finite and > 0" + got(resolution_m));
  if (mode != FrontierMode::Traversable && mode != FrontierMode::Projected2D && mode != FrontierMode::Unconstrained3D)
    return bad("mode", "unknown frontier mode" + got(int(mode)));
  if (headroom_layers < 1) return bad("headroom_layers", "must be >= 1" + got(headroom_layers));
  if (headroom_layers > 64) return bad("headroom_layers", "must be <= 64" + got(headroom_layers));
  if (!std::isfinite(column_half_height_m) || column_half_height_m < 0.0 || column_half_height_m > 64 * resolution_m)
    return bad("column_half_height_m", "must be finite, >= 0 and <= 64 voxels" + got(column_half_height_m));
  if (min_cluster_size < 1) return bad("min_cluster_size", "must be >= 1" + got(min_cluster_size));
  if (max_cluster_size < 2) return bad("max_cluster_size", "must be >= 2" + got(max_cluster_size));
  if (!std::isfinite(max_cluster_extent_m) || max_cluster_extent_m < resolution_m)
    return bad("max_cluster_extent_m", "must be finite and >= resolution" + got(max_cluster_extent_m));
  if (!std::isfinite(band_min_m) || !std::isfinite(band_max_m) || !(band_min_m < band_max_m))
    return bad("band_min_m", "must be finite and < band_max_m" + got(band_min_m));
  if (Validation p = perception.validate()) {
    p->field = "FrontierManager.perception." + p->field.substr(p->field.find('.') + 1);
    return p;
  }
  return std::nullopt;
}

FrontierManager::FrontierManager(const Config& config, const GridGeometry& geometry)
    : config_(config), geometry_(geometry) {
  if (Validation issue = config_.validate(geometry.resolution_m())) throw ConfigError(*issue);
  column_layers_ = geometry_.voxels_for(config_.column_half_height_m);
  cache_ = std::make_unique<BlockCache>();
}

FrontierManager::FrontierManager(FrontierManager&&) noexcept = default;
FrontierManager& FrontierManager::operator=(FrontierManager&&) noexcept = default;
FrontierManager::~FrontierManager() = default;

bool FrontierManager::test_candidate(const TraversabilityLayer& trav, const VoxelIndex& v) const {
  TravReader reader(trav);
  return candidate_rule(reader, v, config_.headroom_layers, column_layers_);
}

const FrontierCluster* FrontierManager::find(uint32_t id) const {
  if (id >= index_of_id_.size() || index_of_id_[id] == kDead) return nullptr;
  return &clusters_[index_of_id_[id]];
}

bool FrontierManager::set_dormant(uint32_t id, bool dormant) {
  if (id >= index_of_id_.size() || index_of_id_[id] == kDead) return false;
  clusters_[index_of_id_[id]].dormant = dormant;
  return true;
}

size_t FrontierManager::num_dormant() const {
  return size_t(std::count_if(clusters_.begin(), clusters_.end(), [](const FrontierCluster& c) { return c.dormant; }));
}
size_t FrontierManager::num_active() const { return clusters_.size() - num_dormant(); }

void FrontierManager::remove_cluster(size_t index) {
  FrontierCluster& c = clusters_[index];
  for (const VoxelIndex& v : c.cells)
    if (uint32_t* w = cache_->word(cells_, v)) *w &= ~kIdMask;
  removed_.push_back(Removed{c.id, c.dormant, c.hash, std::move(c.cells)});
  index_of_id_[c.id] = kDead;
  if (index + 1 != clusters_.size()) {
    clusters_[index] = std::move(clusters_.back());
    index_of_id_[clusters_[index].id] = uint32_t(index);
  }
  clusters_.pop_back();
  ++stats_.removed;
}

void FrontierManager::reset_state() {
  cache_->reset();
  while (!clusters_.empty()) remove_cluster(clusters_.size() - 1);
  cells_.clear();
  cache_->reset();
}

void FrontierManager::update(const TraversabilityLayer& trav, const TraversableUpdate& changes) {
  TRAVEXPLORER_ASSERT(config_.mode == FrontierMode::Traversable, "update() needs FrontierMode::Traversable");
  stats_ = {};
  if (changes.became_traversable.empty() && changes.became_untraversable.empty() && changes.candidate_changed.empty())
    return;
  const int kh = config_.headroom_layers, col = column_layers_;
  TravReader reader(trav);
  cache_->reset();
  dirty_.clear();
  seeds_.clear();
  // The voxels whose candidate test reads a changed voxel u: u itself, the
  // K_h voxels below it, and the +-column voxels of its 4-neighbour columns.
  auto mark = [&](const VoxelIndex& v) {
    uint32_t* w = cache_->word(cells_, v);
    if (w == nullptr) {
      if (!reader(v)) return;  // neither traversable nor a stored candidate
      w = &cells_.at(v);
      cache_->forget(v);
    } else if (!(*w & kCandidateBit) && !reader(v)) {
      return;
    }
    if (*w & kDirtyBit) return;
    *w |= kDirtyBit;
    dirty_.push_back(v);
  };
  auto mark_around = [&](const VoxelIndex& u) {
    for (int d = 0; d <= kh; ++d) mark({u.x, u.y, u.z - d});
    for (const VoxelIndex& n : kN4)
      for (int dz = -col; dz <= col; ++dz) mark({u.x - n.x, u.y - n.y, u.z + dz});
  };
  for (const VoxelIndex& u : changes.became_traversable) mark_around(u);
  for (const VoxelIndex& u : changes.became_untraversable) mark_around(u);
  for (const VoxelIndex& u : changes.candidate_changed) mark_around(u);

  removed_.clear();
  if (config_.aabb_removal) {
    // The paper's rule: remove every cluster whose AABB intersects the expanded B_m^t.
    IndexBox reach = changes.updated;
    for (const VoxelIndex& u : changes.became_traversable) reach.extend(u);
    for (const VoxelIndex& u : changes.became_untraversable) reach.extend(u);
    for (const VoxelIndex& u : changes.candidate_changed) reach.extend(u);
    reach = reach.expanded(1, 1, std::max(kh, col));
    for (size_t i = clusters_.size(); i-- > 0;) {
      if (!clusters_[i].box.intersects(reach)) continue;
      for (const VoxelIndex& v : clusters_[i].cells) seeds_.push_back(v);
      remove_cluster(i);
    }
  }
  // Re-test the dirty voxels. A lost candidate removes its cluster and seeds
  // its 26-neighbours (every piece of a component it splits touches it); a new
  // candidate is a seed (growth absorbs the clusters it connects to).
  for (const VoxelIndex& v : dirty_) {
    uint32_t& w = *cache_->word(cells_, v);
    w &= ~kDirtyBit;
    const bool was = w & kCandidateBit;
    const bool now = candidate_rule(reader, v, kh, col);
    ++stats_.evaluated;
    if (now == was) continue;
    if (now) {
      w |= kCandidateBit;
      seeds_.push_back(v);
      continue;
    }
    w &= ~kCandidateBit;
    if (const uint32_t id = w & kIdMask) remove_cluster(index_of_id_[id]);
    for (int dz = -1; dz <= 1; ++dz)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx)
          if (dx != 0 || dy != 0 || dz != 0) seeds_.push_back({v.x + dx, v.y + dy, v.z + dz});
  }
  grow_from_seeds(&trav);
}

void FrontierManager::extract_full(const TraversabilityLayer& trav) {
  TRAVEXPLORER_ASSERT(config_.mode == FrontierMode::Traversable, "extract_full() needs FrontierMode::Traversable");
  stats_ = {};
  removed_.clear();
  reset_state();
  seeds_.clear();
  TravReader reader(trav);
  trav.for_each_traversable([&](const VoxelIndex& v) {
    ++stats_.evaluated;
    if (!candidate_rule(reader, v, config_.headroom_layers, column_layers_)) return;
    cells_.at(v) = kCandidateBit;
    seeds_.push_back(v);
  });
  grow_from_seeds(&trav);
}

void FrontierManager::extract_baseline(const VoxelMap& map, const Vec3& robot_support_world) {
  TRAVEXPLORER_ASSERT(config_.mode != FrontierMode::Traversable, "extract_baseline() needs a baseline mode");
  stats_ = {};
  removed_.clear();
  reset_state();
  seeds_.clear();
  if (config_.mode == FrontierMode::Projected2D)
    projected_2d_frontier_cells(map, robot_support_world.z(), config_.band_min_m, config_.band_max_m, seeds_);
  else
    unconstrained_3d_frontier_cells(map, seeds_);
  stats_.evaluated = seeds_.size();
  for (const VoxelIndex& v : seeds_) cells_.at(v) = kCandidateBit;
  grow_from_seeds(nullptr);
}

void FrontierManager::grow_from_seeds(const TraversabilityLayer* trav) {
  grown_.clear();
  // No block is allocated while growing: a direct-mapped block cache is valid throughout.
  cache_->reset();
  auto word = [&](const VoxelIndex& v) { return cache_->word(cells_, v); };
  for (const VoxelIndex& s : seeds_) {
    uint32_t* ws = word(s);
    if (ws == nullptr || !(*ws & kCandidateBit) || (*ws & kVisitedBit)) continue;
    *ws |= kVisitedBit;
    component_.clear();
    queue_.clear();
    queue_.push_back(s);
    for (size_t head = 0; head < queue_.size(); ++head) {
      const VoxelIndex c = queue_[head];
      component_.push_back(c);
      grown_.push_back(c);
      const uint32_t id = *word(c) & kIdMask;
      if (id != 0) remove_cluster(index_of_id_[id]);  // the component continues into a kept cluster: absorb it
      for (int dz = -1; dz <= 1; ++dz)
        for (int dy = -1; dy <= 1; ++dy)
          for (int dx = -1; dx <= 1; ++dx) {
            if (dx == 0 && dy == 0 && dz == 0) continue;
            const VoxelIndex n{c.x + dx, c.y + dy, c.z + dz};
            uint32_t* wn = word(n);
            if (wn == nullptr || !(*wn & kCandidateBit) || (*wn & kVisitedBit)) continue;
            *wn |= kVisitedBit;
            queue_.push_back(n);
          }
    }
    build_component(component_, trav);
  }
  for (const VoxelIndex& c : grown_) *word(c) &= ~kVisitedBit;
  stats_.grown_cells = grown_.size();
  for (Removed& r : removed_) {
    r.cells.clear();
    spare_cells_.push_back(std::move(r.cells));
  }
  removed_.clear();
}

void FrontierManager::build_component(std::vector<VoxelIndex>& cells, const TraversabilityLayer* trav) {
  if (cells.size() < size_t(config_.min_cluster_size)) return;  // dropped: candidates without a cluster
  std::sort(cells.begin(), cells.end());
  split_and_add(std::span<VoxelIndex>(cells), trav);
}

void FrontierManager::split_and_add(std::span<VoxelIndex> cells, const TraversabilityLayer* trav) {
  // Centroid and xy extent, in the sorted order (both paths sum identically).
  const VoxelIndex o = cells.front();
  Vec3 mean(0, 0, 0);
  for (const VoxelIndex& c : cells) mean += Vec3(c.x - o.x, c.y - o.y, c.z - o.z);
  mean /= double(cells.size());
  const double limit_vox = config_.max_cluster_extent_m / geometry_.resolution_m();
  bool split = cells.size() > size_t(config_.max_cluster_size);
  for (size_t i = 0; i < cells.size() && !split; ++i) {
    const double dx = cells[i].x - o.x - mean.x(), dy = cells[i].y - o.y - mean.y();
    split = dx * dx + dy * dy > limit_vox * limit_vox;
  }
  if (split && cells.size() >= 2) {
    Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
    for (const VoxelIndex& c : cells) {
      const Vec3 d = Vec3(c.x - o.x, c.y - o.y, c.z - o.z) - mean;
      cov += d * d.transpose();
    }
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(cov);
    const Vec3 axis = eig.eigenvectors().col(2);  // principal axis (largest eigenvalue)
    auto first_half = [&](const VoxelIndex& c) {
      return (Vec3(c.x - o.x, c.y - o.y, c.z - o.z) - mean).dot(axis) >= 0.0;
    };
    // stable_partition allocates a buffer; partition then re-sort keeps both halves sorted.
    auto mid = std::partition(cells.begin(), cells.end(), first_half);
    const size_t n1 = size_t(mid - cells.begin());
    if (n1 > 0 && n1 < cells.size()) {
      std::sort(cells.begin(), mid);
      std::sort(mid, cells.end());
      split_and_add(cells.subspan(0, n1), trav);
      split_and_add(cells.subspan(n1), trav);
      return;
    }
    std::sort(cells.begin(), cells.end());
  }
  add_cluster(cells, trav);
}

void FrontierManager::add_cluster(std::span<const VoxelIndex> cells, const TraversabilityLayer* trav) {
  FrontierCluster c;
  if (!spare_cells_.empty()) {
    c.cells = std::move(spare_cells_.back());
    spare_cells_.pop_back();
  }
  c.cells.assign(cells.begin(), cells.end());
  c.hash = hash_cells(cells);
  const VoxelIndex o = cells.front();
  Vec3 mean(0, 0, 0);
  int semantic = 0, geometric = 0;
  for (const VoxelIndex& v : cells) {
    c.box.extend(v);
    mean += Vec3(v.x - o.x, v.y - o.y, v.z - o.z);
    if (trav != nullptr) {
      const bool s = trav->in_semantic(v), g = trav->in_geometric(v);
      semantic += s && !g;
      geometric += g && !s;
    }
  }
  mean /= double(cells.size());
  const double r = geometry_.resolution_m();
  c.centroid_world = (Vec3(o.x + 0.5, o.y + 0.5, o.z + 0.5) + mean) * r;
  double best = std::numeric_limits<double>::infinity();
  for (const VoxelIndex& v : cells) {
    const double d2 = (Vec3(v.x - o.x, v.y - o.y, v.z - o.z) - mean).squaredNorm();
    if (d2 < best) {
      best = d2;
      c.representative = v;
    }
  }
  c.representative_world = geometry_.center_of(c.representative);
  c.source = semantic > geometric ? FrontierSource::Semantic : FrontierSource::Geometric;
  c.id = 0;
  for (Removed& rm : removed_) {
    if (rm.id != 0 && rm.hash == c.hash && rm.cells.size() == cells.size() &&
        std::equal(cells.begin(), cells.end(), rm.cells.begin())) {
      c.id = rm.id;
      c.dormant = rm.dormant;
      rm.id = 0;
      ++stats_.kept_ids;
      break;
    }
  }
  if (c.id == 0) {
    TRAVEXPLORER_ASSERT(next_id_ <= kIdMask, "frontier cluster ids exhausted");
    c.id = next_id_++;
    ++stats_.new_ids;
  }
  if (index_of_id_.size() <= c.id) index_of_id_.resize(size_t(c.id) + 1 + index_of_id_.size() / 2, kDead);
  index_of_id_[c.id] = uint32_t(clusters_.size());
  for (const VoxelIndex& v : cells) {
    uint32_t* w = cache_->word(cells_, v);
    TRAVEXPLORER_ASSERT(w != nullptr, "a cluster cell is a stored candidate");
    *w = (*w & ~kIdMask) | c.id;
  }
  clusters_.push_back(std::move(c));
}

}  // namespace travexplorer
