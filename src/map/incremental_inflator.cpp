#include "travexplorer/map/incremental_inflator.hpp"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>
#include <string>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

// How this realises Eqs. 2-3 of Sec. III-B exactly.
//
// Eq. 2 collects C^t = (O^{t-1} \ O^t) u (M_trav^t \ M_trav^{t-1}): voxels that
// stopped being sources (occupied -> free, non-traversable -> traversable).
// The paper clears the inflated labels in N_inf(v) for v in C^t and then
// re-inflates R_inf = u_{v in S_inf} N_inf(v) from the sources
// S_inf = Omega ∩ O \ M_trav of the local update region (Eq. 3). We keep, per
// voxel, how many sources cover it; then
//   * "clear N_inf(v), v in C^t" = subtract v's kernel from the counts, and
//   * "re-inflate from S_inf"     = the counts of every other source in Omega
//     are still there, so a voxel stays inflated exactly when another source
//     covers it; new sources (free/unknown -> occupied, traversable ->
//     non-traversable) add their kernel.
// A 0 <-> nonzero transition of a count is a change of O_inf. Sources are
// O \ M_m (candidates before inflation is removed), not O \ M_trav: M_trav
// depends on O_inf, and using it would let an inflated candidate inflate.
// The change lists of the occupancy and candidate updates are the
// "maybe changed" set; each listed voxel is re-checked against a stored source
// bit, so duplicates and flip-backs cost nothing.
//
// Kernel decomposition. N_inf(s) = disc(r_xy) x {-dz_max..-dz_min}. Coverage
// of v = #{disc cells d : column(v - d) > 0} with column(c) = #sources at
// c + (0, 0, dz), dz in [dz_min, dz_max]. A source flip changes <= L column
// counts (L = number of layers, 13 at the defaults); only a column count that
// flips 0 <-> nonzero touches a disc (37 cells at the defaults). Sources in
// walls are stacked vertically, so most flips stop in the 1-D window. Cost per
// changed voxel <= L (1 + |disc|) = O(|N_inf|), independent of the map size;
// in practice ~L + |disc| * (flipped columns per source).

namespace travexplorer {

namespace {
constexpr double kEps = 1e-6;  // voxel units: tolerance of the kernel bounds

ConfigIssue bad(const char* field, const std::string& message) {
  return {std::string("IncrementalInflator.") + field, message};
}
std::string got(double v) { return " (got " + std::to_string(v) + ")"; }

int32_t floor_div8(int32_t v) { return v >> 3; }
}  // namespace

Validation InflatorConfig::validate(double resolution_m) const {
  if (!(resolution_m > 0.0) || !std::isfinite(resolution_m))
    return ConfigIssue{"IncrementalInflator.resolution_m", "must be finite and > 0" + got(resolution_m)};
  if (!std::isfinite(radius_xy_m) || radius_xy_m < 0.0)
    return bad("radius_xy_m", "must be finite and >= 0" + got(radius_xy_m));
  if (radius_xy_m < resolution_m)
    return bad("radius_xy_m", "must be >= resolution " + std::to_string(resolution_m) + got(radius_xy_m));
  if (!std::isfinite(min_height_m) || min_height_m < 0.0)
    return bad("min_height_m", "must be finite and >= 0" + got(min_height_m));
  if (!std::isfinite(max_height_m) || max_height_m < 0.0)
    return bad("max_height_m", "must be finite and >= 0" + got(max_height_m));
  if (!(min_height_m < max_height_m))
    return bad("min_height_m", "must be < max_height_m " + std::to_string(max_height_m) + got(min_height_m));
  const double rho = radius_xy_m / resolution_m;
  if (rho > 100.0) return bad("radius_xy_m", "disc exceeds 32767 voxels at this resolution" + got(radius_xy_m));
  const double lo = std::ceil(min_height_m / resolution_m - kEps);
  const double hi = std::floor(max_height_m / resolution_m + kEps);
  if (lo > hi)
    return bad("max_height_m", "no voxel layer between min_height_m and max_height_m at resolution " +
                                   std::to_string(resolution_m) + got(max_height_m));
  if (hi - lo + 1 > 127)
    return bad("max_height_m", "kernel spans more than 127 layers at this resolution" + got(max_height_m));
  return std::nullopt;
}

InflationKernel InflationKernel::from(const InflatorConfig& config, double resolution_m) {
  InflationKernel k;
  const double rho = config.radius_xy_m / resolution_m;
  const double rho2 = rho * rho + kEps;
  k.radius = int32_t(std::floor(rho + kEps));
  k.dz_min = int32_t(std::ceil(config.min_height_m / resolution_m - kEps));
  k.dz_max = int32_t(std::floor(config.max_height_m / resolution_m + kEps));
  k.half_width.resize(2 * size_t(k.radius) + 1);
  for (int32_t dy = -k.radius; dy <= k.radius; ++dy) {
    int32_t w = 0;
    while (double((w + 1) * (w + 1) + dy * dy) <= rho2) ++w;
    const int32_t row = dy + k.radius;  // >= 0
    k.half_width[size_t(row)] = w;
  }
  return k;
}

int32_t InflationKernel::disc_size() const {
  int32_t n = 0;
  for (int32_t w : half_width) n += 2 * w + 1;
  return n;
}

IncrementalInflator::IncrementalInflator(const Config& config, const GridGeometry& geometry)
    : config_(config), geometry_(geometry) {
  if (Validation issue = config_.validate(geometry_.resolution_m())) throw ConfigError(*issue);
  kernel_ = InflationKernel::from(config_, geometry_.resolution_m());
  build_disc_plans();
}

IncrementalInflator IncrementalInflator::clone() const {
  IncrementalInflator out(config_, geometry_);
  out.counts_ = counts_.clone();
  out.columns_ = columns_.clone();
  return out;
}

void IncrementalInflator::shrink_buffers() {
  for (std::vector<VoxelIndex>* v :
       {&update_.became_inflated, &update_.became_uninflated, &pending_on_, &pending_off_, &sources_scratch_}) {
    v->clear();
    v->shrink_to_fit();
  }
  update_.updated = IndexBox{};
  block_scratch_.clear();
  block_scratch_.shrink_to_fit();
}

size_t IncrementalInflator::memory_bytes() const { return counts_.memory_bytes() + columns_.memory_bytes(); }

const InflationUpdate& IncrementalInflator::update(const VoxelMap& map, const TraversabilityLayer& trav,
                                                   const OccupancyUpdate& occupancy,
                                                   const TraversabilityUpdate& candidates) {
  TRAVEXPLORER_ASSERT(map.geometry().resolution_m() == geometry_.resolution_m(), "map and inflator resolutions differ");
  // Unknown -> Free (became_free) never changes the source status.
  return update(
      {occupancy.became_occupied, occupancy.became_unoccupied, candidates.became_candidate, candidates.lost_candidate},
      [&](const VoxelIndex& v) { return map.is_occupied(v) && !trav.is_candidate(v); });
}

const InflationUpdate& IncrementalInflator::apply_pending() {
  update_.clear();
  // Additions first: a voxel covered by both a removed and an added source
  // then never passes through zero.
  for (const VoxelIndex& v : pending_on_) {
    uint8_t* block = columns_cache_.get(columns_, floor_div8(v.x), floor_div8(v.y), floor_div8(v.z), true);
    uint8_t& cell = block[BlockGrid<uint8_t>::offset_of(v)];
    if (cell & kSourceBit) continue;
    cell |= kSourceBit;
    add_source(v);
  }
  for (const VoxelIndex& v : pending_off_) {
    uint8_t* block = columns_cache_.get(columns_, floor_div8(v.x), floor_div8(v.y), floor_div8(v.z), false);
    if (block == nullptr) continue;
    uint8_t& cell = block[BlockGrid<uint8_t>::offset_of(v)];
    if (!(cell & kSourceBit)) continue;
    cell &= kColumnMask;
    remove_source(v);
  }
  return update_;
}

// Column stage: the 1-D window below the source, one block pointer per run of
// up to 8 voxels along z.
void IncrementalInflator::add_source(const VoxelIndex& s) {
  const int32_t bx = floor_div8(s.x), by = floor_div8(s.y);
  const int xy = (s.x & 7) | ((s.y & 7) << 3);
  const int32_t z_lo = s.z - kernel_.dz_max, z_hi = s.z - kernel_.dz_min;
  for (int32_t z0 = z_lo; z0 <= z_hi;) {
    const int32_t z1 = std::min(z_hi, (z0 | 7));
    uint8_t* block = columns_cache_.get(columns_, bx, by, floor_div8(z0), true);
    for (int32_t z = z0; z <= z1; ++z) {
      uint8_t& cell = block[xy | ((z & 7) << 6)];
      if ((cell & kColumnMask) == 0) disc_add(s.x, s.y, z);
      ++cell;
    }
    z0 = z1 + 1;
  }
}

void IncrementalInflator::remove_source(const VoxelIndex& s) {
  const int32_t bx = floor_div8(s.x), by = floor_div8(s.y);
  const int xy = (s.x & 7) | ((s.y & 7) << 3);
  const int32_t z_lo = s.z - kernel_.dz_max, z_hi = s.z - kernel_.dz_min;
  for (int32_t z0 = z_lo; z0 <= z_hi;) {
    const int32_t z1 = std::min(z_hi, (z0 | 7));
    uint8_t* block = columns_cache_.get(columns_, bx, by, floor_div8(z0), false);
    TRAVEXPLORER_ASSERT(block != nullptr, "column block of a source is missing");
    for (int32_t z = z0; z <= z1; ++z) {
      uint8_t& cell = block[xy | ((z & 7) << 6)];
      --cell;
      if ((cell & kColumnMask) == 0) disc_remove(s.x, s.y, z);
    }
    z0 = z1 + 1;
  }
}

// Disc stage. A block row along x is 8 uint16 = 16 bytes, so each disc row
// segment inside one block is a single masked 8-lane add; block pointers are
// resolved once per disc and block column (lazily, so removals never
// allocate and additions allocate only blocks the disc touches).
namespace {
using Lanes = uint16_t __attribute__((vector_size(16)));  // one block row: 8 voxels along x

struct LaneMasks {
  Lanes mask[64];  // [lo * 8 + hi]: lanes lo..hi set to 1
  LaneMasks() {
    for (int lo = 0; lo < 8; ++lo)
      for (int hi = 0; hi < 8; ++hi)
        for (int l = 0; l < 8; ++l) mask[lo * 8 + hi][l] = (l >= lo && l <= hi) ? 1 : 0;
  }
};
const LaneMasks kLaneMasks;

// Bit l set iff lane l of v is nonzero.
unsigned lane_bits(Lanes v) {
#if defined(__SSE2__)
  __m128i x;
  std::memcpy(&x, &v, sizeof(x));
  const __m128i nonzero = _mm_xor_si128(_mm_cmpeq_epi16(x, _mm_setzero_si128()), _mm_set1_epi16(-1));
  return unsigned(_mm_movemask_epi8(_mm_packs_epi16(nonzero, _mm_setzero_si128())));
#else
  unsigned bits = 0;
  for (int l = 0; l < 8; ++l) bits |= unsigned(v[l] != 0) << l;
  return bits;
#endif
}
}  // namespace

// Plans: for each position of the disc centre inside its block (x & 7, y & 7)
// the blocks the disc touches (relative to the centre's block) and one
// masked row op per (row, block), so the hot loop does no coordinate
// arithmetic.
void IncrementalInflator::build_disc_plans() {
  const int32_t R = kernel_.radius;
  disc_plans_.assign(64, DiscPlan{});
  disc_ops_.clear();
  disc_plan_blocks_.clear();
  size_t max_blocks = 0;
  for (int cy = 0; cy < 8; ++cy)
    for (int cx = 0; cx < 8; ++cx) {
      DiscPlan& plan = disc_plans_[size_t(cx | (cy << 3))];
      plan.first_block = uint32_t(disc_plan_blocks_.size());
      plan.first_op = uint32_t(disc_ops_.size());
      auto slot_of = [&](int32_t dbx, int32_t dby) {
        for (uint32_t k = plan.first_block; k < disc_plan_blocks_.size(); ++k)
          if (disc_plan_blocks_[k].dbx == dbx && disc_plan_blocks_[k].dby == dby) return uint16_t(k - plan.first_block);
        disc_plan_blocks_.push_back({dbx, dby});
        return uint16_t(disc_plan_blocks_.size() - 1 - plan.first_block);
      };
      for (int32_t dy = -R; dy <= R; ++dy) {
        const int32_t row = dy + R;  // >= 0
        const int32_t yy = cy + dy, w = kernel_.half_width[size_t(row)];
        const int32_t dby = floor_div8(yy);
        const int32_t xl = cx - w, xh = cx + w;
        for (int32_t b = floor_div8(xl); b <= floor_div8(xh); ++b) {
          const int lo = std::max(xl, b * 8) - b * 8, hi = std::min(xh, b * 8 + 7) - b * 8;
          disc_ops_.push_back({slot_of(b, dby), uint8_t((yy & 7) << 3), uint8_t(lo * 8 + hi)});
        }
      }
      plan.num_blocks = uint32_t(disc_plan_blocks_.size()) - plan.first_block;
      plan.num_ops = uint32_t(disc_ops_.size()) - plan.first_op;
      max_blocks = std::max<size_t>(max_blocks, plan.num_blocks);
    }
  disc_blocks_.assign(max_blocks, nullptr);
}

template <bool kAdd>
void IncrementalInflator::disc(int32_t x, int32_t y, int32_t z) {
  const DiscPlan& plan = disc_plans_[size_t((x & 7) | ((y & 7) << 3))];
  const int32_t bx = floor_div8(x), by = floor_div8(y), bz = floor_div8(z);
  const int zoff = (z & 7) << 6;
  uint16_t** ptrs = disc_blocks_.data();
  const DiscBlock* blocks = &disc_plan_blocks_[plan.first_block];
  for (uint32_t k = 0; k < plan.num_blocks; ++k) {
    ptrs[k] = counts_cache_.get(counts_, bx + blocks[k].dbx, by + blocks[k].dby, bz, kAdd);
    if constexpr (!kAdd) TRAVEXPLORER_ASSERT(ptrs[k] != nullptr, "coverage block of an inflated voxel is missing");
  }
  const DiscOp* ops = &disc_ops_[plan.first_op];
  for (uint32_t k = 0; k < plan.num_ops; ++k) {
    const DiscOp op = ops[k];
    const Lanes m = kLaneMasks.mask[op.mask];
    uint16_t* cells = ptrs[op.block] + zoff + op.row;
    Lanes old;
    std::memcpy(&old, cells, sizeof(Lanes));
    const Lanes now = kAdd ? Lanes(old + m) : Lanes(old - m);
    std::memcpy(cells, &now, sizeof(Lanes));
    // Lanes that passed 0 <-> nonzero: changes of O_inf.
    const Lanes flipped = Lanes(kAdd ? (old == 0) : (now == 0)) & m;
    unsigned bits = lane_bits(flipped);
    if (bits == 0) continue;
    const int32_t x0 = (bx + blocks[op.block].dbx) * 8;
    const int32_t yy = (by + blocks[op.block].dby) * 8 + (op.row >> 3);
    std::vector<VoxelIndex>& out = kAdd ? update_.became_inflated : update_.became_uninflated;
    update_.updated.extend(VoxelIndex{x0 + std::countr_zero(bits), yy, z});
    update_.updated.extend(VoxelIndex{x0 + 31 - std::countl_zero(bits), yy, z});
    do {
      out.push_back({x0 + std::countr_zero(bits), yy, z});
      bits &= bits - 1;
    } while (bits != 0);
  }
}

void IncrementalInflator::disc_add(int32_t x, int32_t y, int32_t z) { disc<true>(x, y, z); }
void IncrementalInflator::disc_remove(int32_t x, int32_t y, int32_t z) { disc<false>(x, y, z); }

const InflationUpdate& IncrementalInflator::inflate_full(const VoxelMap& map, const TraversabilityLayer& trav) {
  TRAVEXPLORER_ASSERT(map.geometry().resolution_m() == geometry_.resolution_m(), "map and inflator resolutions differ");
  sources_scratch_.clear();
  map.for_each_occupied([&](const VoxelIndex& v) {
    if (!trav.is_candidate(v)) sources_scratch_.push_back(v);
  });
  return inflate_full(std::span<const VoxelIndex>(sources_scratch_));
}

// The reference, in three batch passes over the whole map (a different code
// path from the interleaved incremental one): (1) source bits, (2) column
// counts of every source's z window, (3) the disc of every voxel with a
// nonzero column count.
//
// The update lists only the difference to the previous state: before the
// passes every count is replaced by kWasInflated (bit 15, free because discs
// hold <= 32767 cells) or 0, so pass 3 reports only voxels that were not
// inflated before, and a final sweep reports the ones no longer inflated.
const InflationUpdate& IncrementalInflator::inflate_full(std::span<const VoxelIndex> sources) {
  return inflate_sources(sources, [](int32_t, int32_t, int32_t) { return true; });
}

// Passes 2 and 3 keep to the blocks `wanted(bx, by, bz)` accepts: column
// counts are stored, and discs applied, only there.
template <typename Wanted>
const InflationUpdate& IncrementalInflator::inflate_sources(std::span<const VoxelIndex> sources, Wanted&& wanted) {
  constexpr uint16_t kWasInflated = 0x8000;
  update_.clear();
  for (const auto& block : counts_.blocks())  // the grid's blocks are owned, mutable objects
    for (uint16_t& c : block->data) c = c ? kWasInflated : 0;
  for (const auto& block : columns_.blocks()) block->data.fill(0);

  // (1) Source bits (duplicates collapse).
  for (const VoxelIndex& s : sources)
    columns_cache_.get(columns_, floor_div8(s.x), floor_div8(s.y), floor_div8(s.z),
                       true)[BlockGrid<uint8_t>::offset_of(s)] |= kSourceBit;
  // (2) Column counts. Pass 2 allocates column blocks, so it walks a snapshot
  // of the block pointers (stable: blocks are never freed individually).
  block_scratch_.clear();
  for (const auto& b : columns_.blocks()) block_scratch_.push_back(b.get());
  for (const BlockGrid<uint8_t>::Block* b : block_scratch_) {
    for (int o = 0; o < BlockGrid<uint8_t>::kVoxelsPerBlock; ++o) {
      if (!(b->data[o] & kSourceBit)) continue;
      const VoxelIndex s = BlockGrid<uint8_t>::voxel_of(b->index, o);
      const int xy = o & 63;
      for (int32_t z0 = s.z - kernel_.dz_max, z_hi = s.z - kernel_.dz_min; z0 <= z_hi;) {
        const int32_t z1 = std::min(z_hi, (z0 | 7));
        if (wanted(b->index.x, b->index.y, floor_div8(z0))) {
          uint8_t* block = columns_cache_.get(columns_, b->index.x, b->index.y, floor_div8(z0), true);
          for (int32_t z = z0; z <= z1; ++z) ++block[xy | ((z & 7) << 6)];
        }
        z0 = z1 + 1;
      }
    }
  }
  // (3) Discs of every nonzero column count (allocates coverage blocks only).
  columns_.for_each([&](const VoxelIndex& v, uint8_t c) {
    if (c & kColumnMask) disc_add(v.x, v.y, v.z);
  });
  // Voxels inflated before and not now.
  for (const auto& block : counts_.blocks()) {
    uint16_t* data = block->data.data();
    for (int o = 0; o < BlockGrid<uint16_t>::kVoxelsPerBlock; ++o) {
      if (!(data[o] & kWasInflated)) continue;
      data[o] &= uint16_t(~kWasInflated);
      if (data[o] != 0) continue;
      const VoxelIndex v = BlockGrid<uint16_t>::voxel_of(block->index, o);
      update_.became_uninflated.push_back(v);
      update_.updated.extend(v);
    }
  }
  return update_;
}

// The region, in blocks (one mask cell per 8^3 block): `near` = blocks that
// may hold a voxel within `reach` of a candidate; `columns` = near dilated
// by the disc radius in x and y (the column counts those voxels' coverage
// reads); `sources` = columns shifted up by the z window (the sources those
// column counts count). Each is a separable dilation of the previous set.
const InflationUpdate& IncrementalInflator::inflate_near(const VoxelMap& map, const TraversabilityLayer& trav,
                                                         int32_t reach_voxels) {
  TRAVEXPLORER_ASSERT(map.geometry().resolution_m() == geometry_.resolution_m(), "map and inflator resolutions differ");
  TRAVEXPLORER_ASSERT(reach_voxels >= 0, "reach must be >= 0");
  constexpr uint8_t kCandidates = 1, kNearX = 2, kNearXY = 4, kNear = 8, kColumnsX = 16, kColumns = 32, kSources = 64;
  BlockGrid<uint8_t> mask;
  std::vector<VoxelIndex> from, to;
  for (const auto& b : trav.flags().blocks())
    if (std::any_of(b->data.begin(), b->data.end(),
                    [](uint8_t f) { return (f & TraversabilityLayer::kCandidate) != 0; })) {
      mask.at(b->index) |= kCandidates;
      from.push_back(b->index);
    }
  // Blocks within d voxels of a voxel of block b: b - ceil(d / 8) .. b + ceil(d / 8).
  auto blocks_for = [](int32_t d) { return (d + 7) >> 3; };
  auto dilate = [&](int axis, int32_t lo, int32_t hi, uint8_t bit) {
    to.clear();
    for (const VoxelIndex& b : from)
      for (int32_t d = lo; d <= hi; ++d) {
        VoxelIndex c = b;
        (axis == 0 ? c.x : axis == 1 ? c.y : c.z) += d;
        uint8_t& m = mask.at(c);
        if (m & bit) continue;
        m |= bit;
        to.push_back(c);
      }
    from.swap(to);
  };
  const int32_t near = blocks_for(reach_voxels), disc = blocks_for(kernel_.radius);
  dilate(0, -near, near, kNearX);
  dilate(1, -near, near, kNearXY);
  dilate(2, -near, near, kNear);
  dilate(0, -disc, disc, kColumnsX);
  dilate(1, -disc, disc, kColumns);
  // A source at z counts in the columns at z - dz, dz in [dz_min, dz_max].
  dilate(2, floor_div8(kernel_.dz_min), floor_div8(kernel_.dz_max + 7), kSources);

  sources_scratch_.clear();
  map.for_each_occupied([&](const VoxelIndex& v) {
    if ((mask.get({floor_div8(v.x), floor_div8(v.y), floor_div8(v.z)}) & kSources) && !trav.is_candidate(v))
      sources_scratch_.push_back(v);
  });
  counts_.clear();
  columns_.clear();
  counts_cache_.reset();
  columns_cache_.reset();
  return inflate_sources(std::span<const VoxelIndex>(sources_scratch_), [&](int32_t bx, int32_t by, int32_t bz) {
    return (mask.get({bx, by, bz}) & kColumns) != 0;
  });
}

}  // namespace travexplorer
