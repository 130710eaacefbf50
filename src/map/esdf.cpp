#include "travexplorer/map/esdf.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

namespace travexplorer {

namespace {
constexpr int32_t kTile = 96;              // inner tile edge, voxels: bounds the scratch memory
constexpr size_t kMaxIncremental = 65536;  // listed inflation changes beyond which update() recomputes the box

int32_t floor_div8(int32_t v) { return v >> 3; }

// 1-D lower envelope of parabolas (Felzenszwalb & Huttenlocher, "Distance
// transforms of sampled functions"): out[i] = min(cap, min_p f[p] + (q0 + i - p)^2)
// for the queries q0 .. q0 + n_out - 1; entries f[p] >= cap are absent.
void lower_envelope(const int32_t* f, int32_t n, int32_t q0, int32_t n_out, int32_t cap, int32_t* v, double* z,
                    uint16_t* out, ptrdiff_t out_stride) {
  int32_t k = -1;
  for (int32_t p = 0; p < n; ++p) {
    if (f[p] >= cap) continue;
    if (k < 0) {
      k = 0;
      v[0] = p;
      z[0] = -std::numeric_limits<double>::infinity();
      z[1] = std::numeric_limits<double>::infinity();
      continue;
    }
    const double fp = double(f[p]) + double(p) * p;
    double s;
    for (;;) {
      const int32_t vk = v[k];
      s = (fp - (double(f[vk]) + double(vk) * vk)) / (2.0 * (p - vk));
      if (s > z[k]) break;
      --k;  // z[0] = -inf stops this at k = 0
    }
    ++k;
    v[k] = p;
    z[k] = s;
    z[k + 1] = std::numeric_limits<double>::infinity();
  }
  if (k < 0) {
    for (int32_t i = 0; i < n_out; ++i) out[i * out_stride] = uint16_t(cap);
    return;
  }
  int32_t j = 0;
  for (int32_t i = 0; i < n_out; ++i) {
    const int32_t q = q0 + i;
    while (z[j + 1] < q) ++j;
    const int32_t d = q - v[j];
    out[i * out_stride] = uint16_t(std::min(cap, d * d + f[v[j]]));
  }
}

// The same for m parabolas at sorted distinct positions pos[k] with values
// f[k] < cap: out[i] = min(cap, min_k f[k] + (q0 + i - pos[k])^2). v receives
// envelope members (indices into pos/f).
void sparse_lower_envelope(const int32_t* pos, const int32_t* f, int32_t m, int32_t q0, int32_t n_out, int32_t cap,
                           int32_t* v, double* z, uint16_t* out, ptrdiff_t out_stride) {
  if (m == 0) {
    for (int32_t i = 0; i < n_out; ++i) out[i * out_stride] = uint16_t(cap);
    return;
  }
  if (m == 1) {
    const int32_t p = pos[0], fp = f[0];
    for (int32_t i = 0; i < n_out; ++i) {
      const int32_t d = q0 + i - p;
      out[i * out_stride] = uint16_t(std::min(cap, d * d + fp));
    }
    return;
  }
  int32_t k = 0;
  v[0] = 0;
  z[0] = -std::numeric_limits<double>::infinity();
  z[1] = std::numeric_limits<double>::infinity();
  for (int32_t c = 1; c < m; ++c) {
    const int32_t p = pos[c];
    const double fp = double(f[c]) + double(p) * p;
    double s;
    for (;;) {
      const int32_t pv = pos[v[k]];
      s = (fp - (double(f[v[k]]) + double(pv) * pv)) / (2.0 * (p - pv));
      if (s > z[k]) break;
      --k;  // z[0] = -inf stops this at k = 0
    }
    ++k;
    v[k] = c;
    z[k] = s;
    z[k + 1] = std::numeric_limits<double>::infinity();
  }
  int32_t j = 0;
  for (int32_t i = 0; i < n_out; ++i) {
    const int32_t q = q0 + i;
    while (z[j + 1] < q) ++j;
    const int32_t d = q - pos[v[j]];
    out[i * out_stride] = uint16_t(std::min(cap, d * d + f[v[j]]));
  }
}

uint16_t g_unknown_block;  // its address marks a tile_blocks_ entry not looked up yet
uint16_t* const kUnknownBlock = &g_unknown_block;
}  // namespace

Validation EsdfConfig::validate(double resolution_m) const {
  auto bad = [](const std::string& m) { return ConfigIssue{"Esdf.max_distance_m", m}; };
  if (!(resolution_m > 0.0) || !std::isfinite(resolution_m))
    return ConfigIssue{"Esdf.resolution_m", "must be finite and > 0 (got " + std::to_string(resolution_m) + ")"};
  if (!std::isfinite(max_distance_m) || max_distance_m < resolution_m)
    return bad("must be finite and >= resolution " + std::to_string(resolution_m) + " (got " +
               std::to_string(max_distance_m) + ")");
  if (max_distance_m > 255.0 * resolution_m)
    return bad("must be <= 255 voxels (got " + std::to_string(max_distance_m) + ")");
  return std::nullopt;
}

Esdf::Esdf(const Config& config, const GridGeometry& geometry) : config_(config), geometry_(geometry), field_(0) {
  if (Validation issue = config_.validate(geometry_.resolution_m())) throw ConfigError(*issue);
  const double rho = config_.max_distance_m / geometry_.resolution_m();
  cap_vox_ = int32_t(std::ceil(rho - 1e-9));
  cap_sq_ = uint16_t(std::ceil(rho * rho - 1e-9));
  field_ = BlockGrid<uint16_t>(cap_sq_);
  distance_table_.resize(size_t(cap_sq_) + 1);
  for (size_t k = 0; k <= cap_sq_; ++k)
    distance_table_[k] = k == cap_sq_
                             ? config_.max_distance_m
                             : std::min(config_.max_distance_m, std::sqrt(double(k)) * geometry_.resolution_m());
  isqrt_.resize(cap_sq_);
  for (int32_t r = 0, k = 0; k < int32_t(cap_sq_); ++k) {
    while ((r + 1) * (r + 1) <= k) ++r;
    isqrt_[size_t(k)] = uint8_t(r);
  }
  column_.resize(size_t(kTile));
}

const EsdfUpdate& Esdf::update_box_recompute(const IncrementalInflator& inflator, const InflationUpdate& inflation) {
  TRAVEXPLORER_ASSERT(inflator.geometry().resolution_m() == geometry_.resolution_m(),
                      "inflator and ESDF resolutions differ");
  update_.clear();
  stats_ = EsdfUpdateStats{};
  if (inflation.updated.empty()) return update_;
  // A voxel's capped distance can change only within cap_vox_ of a changed
  // voxel (d^2 < D implies |d|_inf <= cap_vox_).
  const IndexBox inner = inflation.updated.expanded(cap_vox_, cap_vox_, cap_vox_);
  update_.recomputed = inner;
  recompute(inflator, inner, true);
  return update_;
}

const EsdfUpdate& Esdf::update(const IncrementalInflator& inflator, const InflationUpdate& inflation) {
  return update_impl(inflator, inflation, false);
}

const EsdfUpdate& Esdf::update_reference(const IncrementalInflator& inflator, const InflationUpdate& inflation) {
  return update_impl(inflator, inflation, true);
}

const EsdfUpdate& Esdf::update_impl(const IncrementalInflator& inflator, const InflationUpdate& inflation,
                                    bool reference) {
  TRAVEXPLORER_ASSERT(inflator.geometry().resolution_m() == geometry_.resolution_m(),
                      "inflator and ESDF resolutions differ");
  update_.clear();
  stats_ = EsdfUpdateStats{};
  if (inflation.updated.empty()) return update_;
  if (inflation.became_inflated.size() + inflation.became_uninflated.size() > kMaxIncremental) {
    update_box_recompute(inflator, inflation);
    stats_.box_fallback = true;
    return update_;
  }
  // Net changes against the stored field: O_old = {d_old == 0}. A voxel
  // listed although it flipped back (or listed twice) drops out here.
  added_.clear();
  removed_.clear();
  auto stored = [&](const VoxelIndex& v) -> uint16_t {
    const uint16_t* block = field_cache_.get(field_, floor_div8(v.x), floor_div8(v.y), floor_div8(v.z), false);
    return block == nullptr ? cap_sq_ : block[(v.x & 7) | ((v.y & 7) << 3) | ((v.z & 7) << 6)];
  };
  for (const VoxelIndex& v : inflation.became_inflated)
    if (inflator.is_inflated(v) && stored(v) != 0) added_.push_back(v);
  for (const VoxelIndex& v : inflation.became_uninflated)
    if (!inflator.is_inflated(v) && stored(v) == 0) removed_.push_back(v);
  stats_.added = added_.size();
  stats_.removed = removed_.size();
  if (added_.empty() && removed_.empty()) return update_;

  cluster_changes();
  obstacle_cache_.reset();  // the inflator may have allocated blocks since the last call
  const int32_t R = cap_vox_;
  for (const Region& region : regions_) {
    const IndexBox reach = region.changes.expanded(R, R, R);
    ++stats_.regions;
    for (int32_t z0 = reach.min.z; z0 <= reach.max.z; z0 += kTile)
      for (int32_t y0 = reach.min.y; y0 <= reach.max.y; y0 += kTile)
        for (int32_t x0 = reach.min.x; x0 <= reach.max.x; x0 += kTile) {
          IndexBox tile;
          tile.min = {x0, y0, z0};
          tile.max = {std::min(reach.max.x, x0 + kTile - 1), std::min(reach.max.y, y0 + kTile - 1),
                      std::min(reach.max.z, z0 + kTile - 1)};
          if (reference)
            update_tile_reference(inflator, tile);
          else
            update_tile(inflator, tile);
        }
  }
  return update_;
}

// Clusters the net changes into boxes: their AABBs per 32^3 cell, then
// greedily merged while one box padded by the cap is no larger than the two
// padded boxes it replaces (so compact changes share one region and distant
// ones keep separate regions). Overlapping regions are harmless: a voxel
// visited again already holds its final value and keeps it (see update_tile).
void Esdf::cluster_changes() {
  constexpr int kCellBits = 5;
  auto cell_key = [](const VoxelIndex& v) {
    return pack_index({v.x >> kCellBits, v.y >> kCellBits, v.z >> kCellBits});
  };
  cell_keys_.clear();
  for (const auto* list : {&added_, &removed_})
    for (const VoxelIndex& v : *list) cell_keys_.push_back(cell_key(v));
  std::sort(cell_keys_.begin(), cell_keys_.end());
  cell_keys_.erase(std::unique(cell_keys_.begin(), cell_keys_.end()), cell_keys_.end());
  regions_.assign(cell_keys_.size(), Region{});
  for (const auto* list : {&added_, &removed_})
    for (const VoxelIndex& v : *list) {
      const size_t i = size_t(std::lower_bound(cell_keys_.begin(), cell_keys_.end(), cell_key(v)) - cell_keys_.begin());
      regions_[i].changes.extend(v);
    }
  const int32_t R = cap_vox_;
  auto cost = [R](const IndexBox& b) { return b.expanded(R, R, R).volume(); };
  for (bool merged = true; merged;) {
    merged = false;
    for (size_t i = 0; i < regions_.size(); ++i)
      for (size_t j = i + 1; j < regions_.size();) {
        IndexBox u = regions_[i].changes;
        u.extend(regions_[j].changes);
        if (cost(u) <= cost(regions_[i].changes) + cost(regions_[j].changes)) {
          regions_[i].changes = u;
          regions_[j] = regions_.back();
          regions_.pop_back();
          merged = true;
        } else {
          ++j;
        }
      }
  }
}

inline uint16_t* Esdf::tile_block(int32_t bx, int32_t by, int32_t bz, bool allocate) {
  uint16_t*& slot = tile_blocks_[(size_t(bz - tile_block0_.z) * tile_nby_ + size_t(by - tile_block0_.y)) * tile_nbx_ +
                                 size_t(bx - tile_block0_.x)];
  if (slot == kUnknownBlock || (slot == nullptr && allocate)) slot = field_cache_.get(field_, bx, by, bz, allocate);
  return slot;
}

// One tile of a region: the same values and the same visiting order as
// update_tile_reference (see there), with d_R and d_A evaluated one column
// at a time from their passes 1-2 (sparse_layers, sparse_column) instead of
// over the whole tile, each column over the z range where it is below the
// cap, and the tile's field blocks looked up once.
void Esdf::update_tile(const IncrementalInflator& inflator, const IndexBox& tile) {
  const int32_t R = cap_vox_;
  const uint16_t D = cap_sq_;
  const IndexBox reach = tile.expanded(R, R, R);
  const VoxelIndex base = reach.min;
  auto pack = [&](const VoxelIndex& v) {
    return (uint64_t(v.z - base.z) << 20) | (uint64_t(v.y - base.y) << 10) | uint64_t(v.x - base.x);
  };
  tile_added_.clear();
  tile_removed_.clear();
  for (const VoxelIndex& v : added_)
    if (reach.contains(v)) tile_added_.push_back(pack(v));
  for (const VoxelIndex& v : removed_)
    if (reach.contains(v)) tile_removed_.push_back(pack(v));
  if (tile_added_.empty() && tile_removed_.empty()) return;

  const int32_t ix = tile.max.x - tile.min.x + 1, iy = tile.max.y - tile.min.y + 1, iz = tile.max.z - tile.min.z + 1;
  ++stats_.tiles;
  const bool any_added = !tile_added_.empty(), any_removed = !tile_removed_.empty();
  if (any_added) sparse_layers(tile_added_, tile, layers_added_);
  if (any_removed) sparse_layers(tile_removed_, tile, layers_removed_);
  tile_block0_ = {floor_div8(tile.min.x), floor_div8(tile.min.y), floor_div8(tile.min.z)};
  tile_nbx_ = floor_div8(tile.max.x) - tile_block0_.x + 1;
  tile_nby_ = floor_div8(tile.max.y) - tile_block0_.y + 1;
  tile_blocks_.assign(size_t(tile_nbx_) * tile_nby_ * (floor_div8(tile.max.z) - tile_block0_.z + 1), kUnknownBlock);
  uint16_t* col = column_.data();

  // Voxels whose nearest obstacle may have been removed: d_old == d_R < D.
  IndexBox raise;
  if (any_removed) {
    for (int32_t yi = 0; yi < iy; ++yi)
      for (int32_t xi = 0; xi < ix; ++xi) {
        const size_t c = size_t(yi) * ix + xi;
        int32_t lo, hi;
        if (!sparse_column(layers_removed_, c, iz, col, lo, hi)) continue;
        const int32_t x = tile.min.x + xi, y = tile.min.y + yi;
        const int xy = (x & 7) | ((y & 7) << 3);
        int32_t first = 0, last = -1;  // tile-relative
        for (int32_t z0 = tile.min.z + lo, z_end = tile.min.z + hi; z0 <= z_end;) {
          const int32_t z1 = std::min(z_end, z0 | 7);
          const uint16_t* block = tile_block(floor_div8(x), floor_div8(y), floor_div8(z0), false);
          if (block != nullptr)
            for (int32_t z = z0; z <= z1; ++z) {
              const uint16_t o = block[xy | ((z & 7) << 6)];
              if (o < D && o == col[z - tile.min.z]) {
                ++stats_.raised_voxels;
                if (last < 0) first = z - tile.min.z;
                last = z - tile.min.z;
              }
            }
          z0 = z1 + 1;
        }
        if (last >= 0) {
          raise.extend(VoxelIndex{x, y, tile.min.z + first});
          raise.extend(VoxelIndex{x, y, tile.min.z + last});
        }
      }
  }
  int32_t rx = 0, rz = 0;
  if (!raise.empty()) {
    rx = raise.max.x - raise.min.x + 1;
    rz = raise.max.z - raise.min.z + 1;
    box_out_.resize(size_t(raise.volume()));
    compute_box(inflator, raise, box_out_.data(), cap_vox_, cap_sq_);
    stats_.recomputed_voxels += size_t(raise.volume());
  }

  // New values where they can differ: d_A's range and the raise box. Write
  // and record what changed.
  for (int32_t yi = 0; yi < iy; ++yi)
    for (int32_t xi = 0; xi < ix; ++xi) {
      const size_t c = size_t(yi) * ix + xi;
      const int32_t x = tile.min.x + xi, y = tile.min.y + yi;
      const bool raise_column =
          !raise.empty() && x >= raise.min.x && x <= raise.max.x && y >= raise.min.y && y <= raise.max.y;
      int32_t a_lo = iz, a_hi = -1;  // tile-relative z range where d_A < D
      if (any_added && !sparse_column(layers_added_, c, iz, col, a_lo, a_hi)) {
        a_lo = iz;
        a_hi = -1;
      }
      int32_t lo = a_lo, hi = a_hi;  // tile-relative z range to visit
      if (raise_column) {
        lo = std::min(lo, raise.min.z - tile.min.z);
        hi = std::max(hi, raise.max.z - tile.min.z);
      }
      if (lo > hi) continue;
      stats_.examined_voxels += size_t(hi - lo + 1);
      const int xy = (x & 7) | ((y & 7) << 3);
      const uint16_t* exact =
          raise_column ? &box_out_[(size_t(y - raise.min.y) * rx + (x - raise.min.x)) * rz] : nullptr;
      const size_t changed_before = update_.changed.size();
      for (int32_t z0 = tile.min.z + lo, z_end = tile.min.z + hi; z0 <= z_end;) {
        const int32_t z1 = std::min(z_end, z0 | 7);
        uint16_t* block = tile_block(floor_div8(x), floor_div8(y), floor_div8(z0), false);
        for (int32_t z = z0; z <= z1; ++z) {
          const int32_t zi = z - tile.min.z;
          const uint16_t o = block == nullptr ? D : block[xy | ((z & 7) << 6)];
          uint16_t v = o;
          if (exact != nullptr && z >= raise.min.z && z <= raise.max.z) {
            v = exact[z - raise.min.z];
          } else if (zi >= a_lo && zi <= a_hi) {
            v = std::min(v, col[zi]);
          }
          if (v == o) continue;
          if (block == nullptr)  // o == D, so v < D
            block = tile_block(floor_div8(x), floor_div8(y), floor_div8(z0), true);
          block[xy | ((z & 7) << 6)] = v;
          update_.changed.emplace_back(x, y, z);
        }
        z0 = z1 + 1;
      }
      if (update_.changed.size() > changed_before) {  // this column's changes are sorted by z
        update_.updated.extend(update_.changed[changed_before]);
        update_.updated.extend(update_.changed.back());
      }
    }
  update_.recomputed.extend(tile);
}

// Passes 1-2 of sparse_edt (see there).
void Esdf::sparse_layers(std::vector<uint64_t>& sources, const IndexBox& tile, SparseLayers& out) {
  const int32_t R = cap_vox_;
  const int32_t D = cap_sq_;
  const int32_t ix = tile.max.x - tile.min.x + 1, iy = tile.max.y - tile.min.y + 1, iz = tile.max.z - tile.min.z + 1;
  std::sort(sources.begin(), sources.end());
  sources.erase(std::unique(sources.begin(), sources.end()), sources.end());
  constexpr uint64_t kMask = 1023;
  // Pass 1: per source row, the squared distance along x for every tile x.
  rows_.clear();
  row_y_.clear();
  out.z.clear();
  layer_first_row_.clear();
  const size_t n = sources.size();
  for (size_t i = 0; i < n;) {
    const uint64_t row_key = sources[i] >> 10;
    size_t j = i + 1;
    while (j < n && (sources[j] >> 10) == row_key) ++j;
    const int32_t ry = int32_t(row_key & kMask), rz = int32_t(row_key >> 10);
    if (out.z.empty() || out.z.back() != rz) {
      out.z.push_back(rz);
      layer_first_row_.push_back(int32_t(row_y_.size()));
    }
    row_y_.push_back(ry);
    const size_t r0 = rows_.size();
    rows_.resize(r0 + size_t(ix));
    uint16_t* g = &rows_[r0];
    size_t k = i;
    for (int32_t xi = 0; xi < ix; ++xi) {
      const int32_t q = xi + R;
      while (k + 1 < j && int32_t(sources[k + 1] & kMask) <= q) ++k;
      int32_t d = std::abs(q - int32_t(sources[k] & kMask));
      if (k + 1 < j) d = std::min(d, int32_t(sources[k + 1] & kMask) - q);
      g[xi] = uint16_t(std::min(D, d * d));
    }
    i = j;
  }
  const int32_t nl = int32_t(out.z.size());
  layer_first_row_.push_back(int32_t(row_y_.size()));
  // Pass 2: per layer and tile x, the lower envelope along y of that layer's rows.
  out.values.resize(size_t(ix) * iy * nl);
  const size_t n_env = size_t(std::max({iy, iz, int32_t(row_y_.size()), nl})) + 2;
  if (env_v_.size() < n_env) {
    env_v_.resize(n_env);
    env_z_.resize(n_env);
    env_f_.resize(n_env);
    env_p_.resize(n_env);
  }
  const ptrdiff_t y_stride = ptrdiff_t(ix) * nl;
  for (int32_t l = 0; l < nl; ++l) {
    const int32_t r0 = layer_first_row_[size_t(l)], r1 = layer_first_row_[size_t(l) + 1];
    for (int32_t xi = 0; xi < ix; ++xi) {
      uint16_t* dst = &out.values[size_t(xi) * nl + l];
      int32_t m = 0;
      for (int32_t r = r0; r < r1; ++r) {
        const int32_t f = rows_[size_t(r) * ix + xi];
        if (f >= D) continue;
        env_p_[size_t(m)] = row_y_[size_t(r)];
        env_f_[size_t(m)] = f;
        ++m;
      }
      sparse_lower_envelope(env_p_.data(), env_f_.data(), m, R, iy, D, env_v_.data(), env_z_.data(), dst, y_stride);
    }
  }
}

// Pass 3 of sparse_edt for one column. Layer l (at tile z p_l - R) with value
// f_l < D is below the cap for |zi - (p_l - R)| <= isqrt(D - 1 - f_l).
bool Esdf::sparse_column(const SparseLayers& layers, size_t c, int32_t iz, uint16_t* col, int32_t& lo, int32_t& hi) {
  const int32_t R = cap_vox_;
  const int32_t D = cap_sq_;
  const size_t nl = layers.z.size();
  const uint16_t* values = &layers.values[c * nl];
  int32_t m = 0, first = std::numeric_limits<int32_t>::max(), last = std::numeric_limits<int32_t>::min();
  for (size_t l = 0; l < nl; ++l) {
    const int32_t f = values[l];
    if (f >= D) continue;
    const int32_t p = layers.z[l], reach = isqrt_[size_t(D - 1 - f)];
    env_p_[size_t(m)] = p;
    env_f_[size_t(m)] = f;
    ++m;
    first = std::min(first, p - R - reach);
    last = std::max(last, p - R + reach);
  }
  if (m == 0) return false;
  lo = std::max(0, first);
  hi = std::min(iz - 1, last);
  if (lo > hi) return false;
  sparse_lower_envelope(env_p_.data(), env_f_.data(), m, R + lo, hi - lo + 1, D, env_v_.data(), env_z_.data(), col + lo,
                        1);
  return true;
}

// One tile of a region. For every voxel v of the tile (exactly, with
// A = added_, R = removed_ and all lists restricted to the tile's reach):
//   d_R(v) == d_old(v) < D  -> v's nearest obstacle may be gone: recomputed
//                              from all obstacles (dense EDT of the AABB of
//                              such voxels);
//   otherwise               -> d_new = min(d_old, d_A) (its nearest obstacle
//                              is still there; new ones can only be closer).
// Both give the final value, so a second visit (overlapping regions) reads
// the final value as d_old and keeps it: min(final, d_A) = final as A is in
// O_new, and a recompute yields the final value again.
void Esdf::update_tile_reference(const IncrementalInflator& inflator, const IndexBox& tile) {
  const int32_t R = cap_vox_;
  const uint16_t D = cap_sq_;
  const IndexBox reach = tile.expanded(R, R, R);
  const VoxelIndex base = reach.min;
  auto pack = [&](const VoxelIndex& v) {
    return (uint64_t(v.z - base.z) << 20) | (uint64_t(v.y - base.y) << 10) | uint64_t(v.x - base.x);
  };
  tile_added_.clear();
  tile_removed_.clear();
  for (const VoxelIndex& v : added_)
    if (reach.contains(v)) tile_added_.push_back(pack(v));
  for (const VoxelIndex& v : removed_)
    if (reach.contains(v)) tile_removed_.push_back(pack(v));
  if (tile_added_.empty() && tile_removed_.empty()) return;

  const int32_t ix = tile.max.x - tile.min.x + 1, iy = tile.max.y - tile.min.y + 1, iz = tile.max.z - tile.min.z + 1;
  const size_t volume = size_t(ix) * iy * iz, columns = size_t(ix) * iy;
  ++stats_.tiles;
  const bool any_added = !tile_added_.empty(), any_removed = !tile_removed_.empty();
  if (any_added) {
    dist_added_.resize(volume);
    range_added_.resize(2 * columns);
    sparse_edt(tile_added_, tile, dist_added_.data(), range_added_.data());
  }
  auto stored = [&](const uint16_t* block, int xy, int32_t z) -> uint16_t {
    return block == nullptr ? D : block[xy | ((z & 7) << 6)];
  };
  // Voxels whose nearest obstacle may have been removed: d_old == d_R < D.
  IndexBox raise;
  if (any_removed) {
    dist_removed_.resize(volume);
    range_removed_.resize(2 * columns);
    sparse_edt(tile_removed_, tile, dist_removed_.data(), range_removed_.data());
    for (int32_t yi = 0; yi < iy; ++yi)
      for (int32_t xi = 0; xi < ix; ++xi) {
        const size_t c = size_t(yi) * ix + xi;
        const int32_t lo = range_removed_[2 * c], hi = range_removed_[2 * c + 1];
        if (lo > hi) continue;
        const int32_t x = tile.min.x + xi, y = tile.min.y + yi;
        const int xy = (x & 7) | ((y & 7) << 3);
        const uint16_t* r = &dist_removed_[c * iz];
        int32_t first = 0, last = -1;  // tile-relative
        for (int32_t z0 = tile.min.z + lo, z_end = tile.min.z + hi; z0 <= z_end;) {
          const int32_t z1 = std::min(z_end, z0 | 7);
          const uint16_t* block = field_cache_.get(field_, floor_div8(x), floor_div8(y), floor_div8(z0), false);
          if (block != nullptr)
            for (int32_t z = z0; z <= z1; ++z) {
              const uint16_t o = block[xy | ((z & 7) << 6)];
              if (o < D && o == r[z - tile.min.z]) {
                ++stats_.raised_voxels;
                if (last < 0) first = z - tile.min.z;
                last = z - tile.min.z;
              }
            }
          z0 = z1 + 1;
        }
        if (last >= 0) {
          raise.extend(VoxelIndex{x, y, tile.min.z + first});
          raise.extend(VoxelIndex{x, y, tile.min.z + last});
        }
      }
  }
  int32_t rx = 0, rz = 0;
  if (!raise.empty()) {
    rx = raise.max.x - raise.min.x + 1;
    rz = raise.max.z - raise.min.z + 1;
    box_out_.resize(size_t(raise.volume()));
    compute_box(inflator, raise, box_out_.data(), cap_vox_, cap_sq_);
    stats_.recomputed_voxels += size_t(raise.volume());
  }

  // New values where they can differ: d_A's range and the raise box. Write
  // and record what changed.
  for (int32_t yi = 0; yi < iy; ++yi)
    for (int32_t xi = 0; xi < ix; ++xi) {
      const size_t c = size_t(yi) * ix + xi;
      const int32_t x = tile.min.x + xi, y = tile.min.y + yi;
      const bool raise_column =
          !raise.empty() && x >= raise.min.x && x <= raise.max.x && y >= raise.min.y && y <= raise.max.y;
      int32_t lo = iz, hi = -1;  // tile-relative z range to visit
      if (any_added) {
        lo = range_added_[2 * c];
        hi = range_added_[2 * c + 1];
      }
      if (raise_column) {
        lo = std::min(lo, raise.min.z - tile.min.z);
        hi = std::max(hi, raise.max.z - tile.min.z);
      }
      if (lo > hi) continue;
      stats_.examined_voxels += size_t(hi - lo + 1);
      const int xy = (x & 7) | ((y & 7) << 3);
      const uint16_t* a = any_added ? &dist_added_[c * iz] : nullptr;
      const int32_t a_lo = any_added ? range_added_[2 * c] : iz, a_hi = any_added ? range_added_[2 * c + 1] : -1;
      const uint16_t* exact =
          raise_column ? &box_out_[(size_t(y - raise.min.y) * rx + (x - raise.min.x)) * rz] : nullptr;
      for (int32_t z0 = tile.min.z + lo, z_end = tile.min.z + hi; z0 <= z_end;) {
        const int32_t z1 = std::min(z_end, z0 | 7);
        uint16_t* block = field_cache_.get(field_, floor_div8(x), floor_div8(y), floor_div8(z0), false);
        for (int32_t z = z0; z <= z1; ++z) {
          const int32_t zi = z - tile.min.z;
          const uint16_t o = stored(block, xy, z);
          uint16_t v = o;
          if (exact != nullptr && z >= raise.min.z && z <= raise.max.z) {
            v = exact[z - raise.min.z];
          } else if (zi >= a_lo && zi <= a_hi) {
            v = std::min(v, a[zi]);
          }
          if (v == o) continue;
          if (block == nullptr)  // o == D, so v < D
            block = field_cache_.get(field_, floor_div8(x), floor_div8(y), floor_div8(z0), true);
          block[xy | ((z & 7) << 6)] = v;
          const VoxelIndex cell{x, y, z};
          update_.changed.push_back(cell);
          update_.updated.extend(cell);
        }
        z0 = z1 + 1;
      }
    }
  update_.recomputed.extend(tile);
}

// Capped squared EDT of a sparse voxel set on `tile` (separable, exact):
// pass 1 along x only on the rows holding sources, pass 2 along y only on the
// layers holding such rows, pass 3 along z over those layers for every
// column of the tile. Sources are packed (z << 20 | y << 10 | x) relative to
// the tile's reach (tile padded by the cap).
void Esdf::sparse_edt(std::vector<uint64_t>& sources, const IndexBox& tile, uint16_t* out, int32_t* ranges) {
  const int32_t R = cap_vox_;
  const int32_t D = cap_sq_;
  const int32_t ix = tile.max.x - tile.min.x + 1, iy = tile.max.y - tile.min.y + 1, iz = tile.max.z - tile.min.z + 1;
  std::sort(sources.begin(), sources.end());
  sources.erase(std::unique(sources.begin(), sources.end()), sources.end());
  constexpr uint64_t kMask = 1023;
  // Pass 1: per source row, the squared distance along x for every tile x.
  rows_.clear();
  row_y_.clear();
  layer_z_.clear();
  layer_first_row_.clear();
  const size_t n = sources.size();
  for (size_t i = 0; i < n;) {
    const uint64_t row_key = sources[i] >> 10;
    size_t j = i + 1;
    while (j < n && (sources[j] >> 10) == row_key) ++j;
    const int32_t ry = int32_t(row_key & kMask), rz = int32_t(row_key >> 10);
    if (layer_z_.empty() || layer_z_.back() != rz) {
      layer_z_.push_back(rz);
      layer_first_row_.push_back(int32_t(row_y_.size()));
    }
    row_y_.push_back(ry);
    const size_t r0 = rows_.size();
    rows_.resize(r0 + size_t(ix));
    uint16_t* g = &rows_[r0];
    size_t k = i;
    for (int32_t xi = 0; xi < ix; ++xi) {
      const int32_t q = xi + R;
      while (k + 1 < j && int32_t(sources[k + 1] & kMask) <= q) ++k;
      int32_t d = std::abs(q - int32_t(sources[k] & kMask));
      if (k + 1 < j) d = std::min(d, int32_t(sources[k + 1] & kMask) - q);
      g[xi] = uint16_t(std::min(D, d * d));
    }
    i = j;
  }
  const int32_t nl = int32_t(layer_z_.size());
  layer_first_row_.push_back(int32_t(row_y_.size()));
  // Pass 2: per layer and tile x, the lower envelope along y of that layer's rows.
  layers_.resize(size_t(ix) * iy * nl);
  const size_t n_env = size_t(std::max({iy, iz, int32_t(row_y_.size()), nl})) + 2;
  if (env_v_.size() < n_env) {
    env_v_.resize(n_env);
    env_z_.resize(n_env);
    env_f_.resize(n_env);
    env_p_.resize(n_env);
  }
  const ptrdiff_t y_stride = ptrdiff_t(ix) * nl;
  for (int32_t l = 0; l < nl; ++l) {
    const int32_t r0 = layer_first_row_[size_t(l)], r1 = layer_first_row_[size_t(l) + 1];
    for (int32_t xi = 0; xi < ix; ++xi) {
      uint16_t* dst = &layers_[size_t(xi) * nl + l];
      int32_t m = 0;
      for (int32_t r = r0; r < r1; ++r) {
        const int32_t f = rows_[size_t(r) * ix + xi];
        if (f >= D) continue;
        env_p_[size_t(m)] = row_y_[size_t(r)];
        env_f_[size_t(m)] = f;
        ++m;
      }
      sparse_lower_envelope(env_p_.data(), env_f_.data(), m, R, iy, D, env_v_.data(), env_z_.data(), dst, y_stride);
    }
  }
  // Pass 3: per tile column, the lower envelope along z of the layers.
  for (int32_t yi = 0; yi < iy; ++yi)
    for (int32_t xi = 0; xi < ix; ++xi) {
      const uint16_t* col = &layers_[(size_t(yi) * ix + xi) * nl];
      int32_t m = 0;
      for (int32_t l = 0; l < nl; ++l) {
        const int32_t f = col[l];
        if (f >= D) continue;
        env_p_[size_t(m)] = layer_z_[size_t(l)];
        env_f_[size_t(m)] = f;
        ++m;
      }
      const size_t c = size_t(yi) * ix + xi;
      // Values below the cap lie within R - 1 layers of a finite layer:
      // tile z index in [first - 2R, last] (the reach starts R below the tile).
      const int32_t lo = m == 0 ? iz : std::max(0, env_p_[0] - 2 * R);
      const int32_t hi = m == 0 ? -1 : std::min(iz - 1, env_p_[size_t(m) - 1]);
      ranges[2 * c] = lo;
      ranges[2 * c + 1] = hi;
      if (lo > hi) {
        ranges[2 * c] = iz;
        ranges[2 * c + 1] = -1;
        continue;
      }
      sparse_lower_envelope(env_p_.data(), env_f_.data(), m, R + lo, hi - lo + 1, D, env_v_.data(), env_z_.data(),
                            out + c * iz + lo, 1);
    }
}

void Esdf::start_over(const IncrementalInflator& inflator) {
  TRAVEXPLORER_ASSERT(inflator.geometry().resolution_m() == geometry_.resolution_m(),
                      "inflator and ESDF resolutions differ");
  update_.clear();
  stats_ = EsdfUpdateStats{};
  field_.clear();
  field_cache_.reset();
}

void Esdf::compute_full(const IncrementalInflator& inflator, const IndexBox& domain) {
  start_over(inflator);
  if (domain.empty()) return;
  update_.recomputed = domain;
  recompute(inflator, domain, false);
}

void Esdf::recompute(const IncrementalInflator& inflator, const IndexBox& inner, bool record) {
  obstacle_cache_.reset();  // the inflator may have allocated blocks since the last call
  for (int32_t z0 = inner.min.z; z0 <= inner.max.z; z0 += kTile)
    for (int32_t y0 = inner.min.y; y0 <= inner.max.y; y0 += kTile)
      for (int32_t x0 = inner.min.x; x0 <= inner.max.x; x0 += kTile) {
        IndexBox tile;
        tile.min = {x0, y0, z0};
        tile.max = {std::min(inner.max.x, x0 + kTile - 1), std::min(inner.max.y, y0 + kTile - 1),
                    std::min(inner.max.z, z0 + kTile - 1)};
        box_out_.resize(size_t(tile.volume()));
        compute_box(inflator, tile, box_out_.data(), cap_vox_, cap_sq_);
        write_box(tile, box_out_.data(), record);
      }
}

// Voxels listed per tile: one compute_box over the tight box of each tile's
// voxels, with the cap lowered to the reach; only the listed voxels are kept.
void Esdf::compute_at(const IncrementalInflator& inflator, std::span<const VoxelIndex> voxels, double reach_m) {
  start_over(inflator);
  obstacle_cache_.reset();
  const double rho = std::clamp(reach_m, geometry_.resolution_m(), config_.max_distance_m) / geometry_.resolution_m();
  const int32_t R = std::min(cap_vox_, int32_t(std::ceil(rho - 1e-9)));
  const int32_t D = std::min<int32_t>(cap_sq_, int32_t(std::ceil(rho * rho - 1e-9)));
  auto tile_of = [](const VoxelIndex& v) {
    auto div = [](int32_t a) { return a >= 0 ? a / kTile : -((-a + kTile - 1) / kTile); };
    return pack_index({div(v.x), div(v.y), div(v.z)});
  };
  std::vector<std::pair<uint64_t, VoxelIndex>> sorted;
  sorted.reserve(voxels.size());
  for (const VoxelIndex& v : voxels) sorted.emplace_back(tile_of(v), v);
  std::sort(sorted.begin(), sorted.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
  for (size_t i = 0; i < sorted.size();) {
    size_t j = i;
    IndexBox inner;
    for (; j < sorted.size() && sorted[j].first == sorted[i].first; ++j) inner.extend(sorted[j].second);
    update_.recomputed.extend(inner);
    const int32_t ix = inner.max.x - inner.min.x + 1, iz = inner.max.z - inner.min.z + 1;
    box_out_.resize(size_t(inner.volume()));
    compute_box(inflator, inner, box_out_.data(), R, D);
    for (; i < j; ++i) {
      const VoxelIndex& v = sorted[i].second;
      const uint16_t d =
          box_out_[(size_t(v.y - inner.min.y) * ix + size_t(v.x - inner.min.x)) * iz + size_t(v.z - inner.min.z)];
      if (d >= D) continue;  // at or beyond the reach: reads as the cap
      field_cache_.get(field_, floor_div8(v.x), floor_div8(v.y), floor_div8(v.z),
                       true)[BlockGrid<uint16_t>::offset_of(v)] = d;
    }
  }
}

// Exact squared EDT of O_inf on `inner`, capped at D, from obstacles in
// `inner` padded by R >= sqrt(D). Pass order x, y, z; each pass keeps only
// what the next one needs (inner x after the x pass, inner y after the y pass).
void Esdf::compute_box(const IncrementalInflator& inflator, const IndexBox& inner, uint16_t* result, int32_t R,
                       int32_t D) {
  const IndexBox outer = inner.expanded(R, R, R);
  const int32_t ix = inner.max.x - inner.min.x + 1, iy = inner.max.y - inner.min.y + 1,
                iz = inner.max.z - inner.min.z + 1;
  const int32_t ox = ix + 2 * R, oy = iy + 2 * R, oz = iz + 2 * R;
  const BlockGrid<uint16_t>& obstacles = inflator.counts();

  row_obstacle_.resize(size_t(ox));
  row_left_.resize(size_t(ox));
  pass_x_.resize(size_t(ix) * oy * oz);
  pass_y_.resize(size_t(ix) * iy * oz);
  const size_t n_max = size_t(std::max(oy, oz)) + 2;
  if (env_v_.size() < n_max) {
    env_v_.resize(n_max);
    env_z_.resize(n_max);
    env_f_.resize(n_max);
    env_p_.resize(n_max);
  }

  // Pass x: 1-D distance to the nearest obstacle along each row of the outer box.
  for (int32_t zo = 0; zo < oz; ++zo) {
    const int32_t z = outer.min.z + zo;
    for (int32_t yo = 0; yo < oy; ++yo) {
      const int32_t y = outer.min.y + yo;
      const int row_off = ((y & 7) << 3) | ((z & 7) << 6);
      bool any = false;
      for (int32_t x0 = outer.min.x; x0 <= outer.max.x;) {
        const int32_t x1 = std::min(outer.max.x, x0 | 7);
        const uint16_t* block = obstacle_cache_.get(obstacles, floor_div8(x0), floor_div8(y), floor_div8(z), false);
        uint8_t* dst = &row_obstacle_[size_t(x0 - outer.min.x)];
        if (block == nullptr) {
          std::fill(dst, dst + (x1 - x0 + 1), uint8_t(0));
        } else {
          for (int32_t x = x0; x <= x1; ++x) {
            const uint8_t o = block[row_off | (x & 7)] != 0;
            dst[x - x0] = o;
            any |= o != 0;
          }
        }
        x0 = x1 + 1;
      }
      uint16_t* out = &pass_x_[size_t(zo) * ix * oy + yo];  // element (zo, xi, yo): stride oy in xi
      if (!any) {
        for (int32_t xi = 0; xi < ix; ++xi) out[size_t(xi) * oy] = uint16_t(D);
        continue;
      }
      constexpr int32_t kFar = 1 << 20;
      int32_t last = -kFar;
      for (int32_t x = 0; x < ox; ++x) {
        if (row_obstacle_[size_t(x)]) last = x;
        row_left_[size_t(x)] = last;
      }
      int32_t next = kFar;
      for (int32_t x = ox - 1; x >= R; --x) {
        if (row_obstacle_[size_t(x)]) next = x;
        if (x >= R + ix) continue;
        const int64_t d = std::min<int64_t>(x - row_left_[size_t(x)], next - x);
        out[size_t(x - R) * oy] = uint16_t(std::min<int64_t>(D, d * d));
      }
    }
  }
  // Pass y: lower envelope along y for every (z, inner x).
  for (int32_t zo = 0; zo < oz; ++zo)
    for (int32_t xi = 0; xi < ix; ++xi) {
      const uint16_t* col = &pass_x_[(size_t(zo) * ix + xi) * oy];
      uint16_t* dst = &pass_y_[size_t(xi) * oz + zo];  // element (yi, xi, zo)
      int32_t lowest = D;
      for (int32_t yo = 0; yo < oy; ++yo) lowest = std::min(lowest, env_f_[size_t(yo)] = col[yo]);
      if (lowest >= D) {  // no obstacle within the cap of this line
        for (int32_t yi = 0; yi < iy; ++yi) dst[size_t(yi) * ix * oz] = uint16_t(D);
        continue;
      }
      lower_envelope(env_f_.data(), oy, R, iy, D, env_v_.data(), env_z_.data(), dst, ptrdiff_t(ix) * oz);
    }
  // Pass z into the result.
  for (int32_t yi = 0; yi < iy; ++yi)
    for (int32_t xi = 0; xi < ix; ++xi) {
      const uint16_t* col = &pass_y_[(size_t(yi) * ix + xi) * oz];
      uint16_t* dst = result + (size_t(yi) * ix + xi) * iz;
      int32_t lowest = D;
      for (int32_t zo = 0; zo < oz; ++zo) lowest = std::min(lowest, env_f_[size_t(zo)] = col[zo]);
      if (lowest >= D) {
        std::fill(dst, dst + iz, uint16_t(D));
        continue;
      }
      lower_envelope(env_f_.data(), oz, R, iz, D, env_v_.data(), env_z_.data(), dst, 1);
    }
}

void Esdf::write_box(const IndexBox& inner, const uint16_t* values_all, bool record) {
  const int32_t D = cap_sq_;
  const int32_t ix = inner.max.x - inner.min.x + 1, iy = inner.max.y - inner.min.y + 1,
                iz = inner.max.z - inner.min.z + 1;
  for (int32_t yi = 0; yi < iy; ++yi)
    for (int32_t xi = 0; xi < ix; ++xi) {
      const uint16_t* column = values_all + (size_t(yi) * ix + xi) * iz;
      const int32_t x = inner.min.x + xi, y = inner.min.y + yi;
      const int xy = (x & 7) | ((y & 7) << 3);
      for (int32_t z0 = inner.min.z; z0 <= inner.max.z;) {
        const int32_t z1 = std::min(inner.max.z, z0 | 7);
        const uint16_t* values = &column[size_t(z0 - inner.min.z)];
        uint16_t* block = field_cache_.get(field_, floor_div8(x), floor_div8(y), floor_div8(z0), false);
        if (block == nullptr) {
          bool below_cap = false;
          for (int32_t z = z0; z <= z1 && !below_cap; ++z) below_cap = values[z - z0] < D;
          if (below_cap) block = field_cache_.get(field_, floor_div8(x), floor_div8(y), floor_div8(z0), true);
        }
        if (block != nullptr) {
          for (int32_t z = z0; z <= z1; ++z) {
            uint16_t& cell = block[xy | ((z & 7) << 6)];
            const uint16_t value = values[z - z0];
            if (cell == value) continue;
            cell = value;
            if (record) {
              const VoxelIndex v{x, y, z};
              update_.changed.push_back(v);
              update_.updated.extend(v);
            }
          }
        }
        z0 = z1 + 1;
      }
    }
}

double Esdf::distance_m(const Vec3& p, Vec3* gradient) const {
  TRAVEXPLORER_ASSERT(p.allFinite(), "ESDF query point must be finite");
  const double r = geometry_.resolution_m();
  const Vec3 q = p / r - Vec3::Constant(0.5);
  const Vec3 f(std::floor(q.x()), std::floor(q.y()), std::floor(q.z()));
  const Vec3 t = q - f;
  const VoxelIndex b{int32_t(f.x()), int32_t(f.y()), int32_t(f.z())};
  double d[2][2][2];
  for (int a = 0; a < 2; ++a)
    for (int c = 0; c < 2; ++c)
      for (int e = 0; e < 2; ++e) d[a][c][e] = distance_m(VoxelIndex{b.x + a, b.y + c, b.z + e});
  const double tx = t.x(), ty = t.y(), tz = t.z();
  const double sx = 1 - tx, sy = 1 - ty, sz = 1 - tz;
  const double value = sz * (sy * (sx * d[0][0][0] + tx * d[1][0][0]) + ty * (sx * d[0][1][0] + tx * d[1][1][0])) +
                       tz * (sy * (sx * d[0][0][1] + tx * d[1][0][1]) + ty * (sx * d[0][1][1] + tx * d[1][1][1]));
  if (gradient != nullptr) {
    const double gx = sz * (sy * (d[1][0][0] - d[0][0][0]) + ty * (d[1][1][0] - d[0][1][0])) +
                      tz * (sy * (d[1][0][1] - d[0][0][1]) + ty * (d[1][1][1] - d[0][1][1]));
    const double gy = sz * (sx * (d[0][1][0] - d[0][0][0]) + tx * (d[1][1][0] - d[1][0][0])) +
                      tz * (sx * (d[0][1][1] - d[0][0][1]) + tx * (d[1][1][1] - d[1][0][1]));
    const double gz = sy * (sx * (d[0][0][1] - d[0][0][0]) + tx * (d[1][0][1] - d[1][0][0])) +
                      ty * (sx * (d[0][1][1] - d[0][1][0]) + tx * (d[1][1][1] - d[1][1][0]));
    *gradient = Vec3(gx, gy, gz) / r;
  }
  return value;
}

}  // namespace travexplorer
