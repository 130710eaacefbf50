#include "travexplorer/map/voxel_map.hpp"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>
#include <limits>

namespace travexplorer {

namespace {

constexpr uint32_t kNoSlot = 0xFFFFFFFFu;
constexpr int kBlockBits = BlockGrid<VoxelMap::Cell>::kSide == 8 ? 3 : -1;
static_assert(kBlockBits == 3, "scratch bit blocks assume 8^3 occupancy blocks");
// Hit points are pushed this far along their ray so that a surface lying
// exactly on a voxel boundary lands in the voxel of the solid behind it.
constexpr double kHitPushM = 1e-4;
constexpr int32_t kMaxIndex = 1 << 20;  // pack_index is unique below this

float logit(double p) { return float(std::log(p / (1.0 - p))); }
VoxelMap::Cell quantise(float l) {
  return VoxelMap::Cell(std::lround(std::clamp(l * VoxelMap::kScale, -32000.0f, 32000.0f)));
}

// Heap bytes malloc really uses for an n-byte request (glibc, 64-bit: 8-byte
// header, 16-byte granularity, 32-byte minimum chunk).
size_t heap_chunk_bytes(size_t n) {
  if (n == 0) return 0;
  return std::max<size_t>(32, (n + 8 + 15) & ~size_t(15));
}
template <typename T>
size_t vector_bytes(const std::vector<T>& v) {
  return heap_chunk_bytes(v.capacity() * sizeof(T));
}

// Sets c to `value` (already clamped) and records the state flip.
inline void assign(VoxelMap::Cell& c, VoxelMap::Cell value, int l_occ, const VoxelIndex& v, OccupancyUpdate& up) {
  const bool was_unknown = c == VoxelMap::kUnknown;
  if (!was_unknown && c == value) return;
  const bool was_occ = !was_unknown && c >= l_occ;
  c = value;
  up.updated.extend(v);
  const bool occ = value >= l_occ;
  if (occ && !was_occ)
    up.became_occupied.push_back(v);
  else if (!occ && was_occ)
    up.became_unoccupied.push_back(v);
  else if (!occ && was_unknown)
    up.became_free.push_back(v);
}

// Applies a clamped log-odds delta (delta relative to 0 when unknown) and
// records the state flip in `up`.
inline void apply(VoxelMap::Cell& c, int delta, int l_min, int l_max, int l_occ, const VoxelIndex& v,
                  OccupancyUpdate& up) {
  const int base = c == VoxelMap::kUnknown ? 0 : int(c);
  assign(c, VoxelMap::Cell(std::clamp(base + delta, l_min, l_max)), l_occ, v, up);
}

// floor() for finite values in int32 range, without a libm call.
inline int32_t fast_floor(double x) {
  const int32_t i = int32_t(x);
  return i - int32_t(double(i) > x);
}

// Two doubles (two int64 masks, two int32, two floats) processed by one
// instruction where the target has SIMD (SSE2, NEON): element-wise IEEE
// arithmetic and conversions, the same results as the scalar operations.
using F64x2 = double __attribute__((vector_size(16)));
using I64x2 = int64_t __attribute__((vector_size(16)));
using I32x2 = int32_t __attribute__((vector_size(8)));
using F32x2 = float __attribute__((vector_size(8)));

// fast_floor of both lanes.
inline I32x2 floor_lanes(F64x2 x) {
  const I32x2 i = __builtin_convertvector(x, I32x2);
  const I64x2 above = __builtin_convertvector(i, F64x2) > x;  // -1 where the truncation rounded up
  return i + __builtin_convertvector(above, I32x2);
}

enum class PointKind { Skip, Hit, Clipped };

// Classifies a point of integrate_points: Hit within [min_range, max_range],
// with `end` the point pushed kHitPushM along the ray (its voxel is the hit)
// and `free_end` the point pulled kHitPushM back towards the origin (the free
// ray stops there, so it never enters the solid the surface bounds); Clipped
// beyond max range with `end` = `free_end` at max range; Skip otherwise.
inline PointKind classify_point(const Vec3f& p_world, const Vec3& o, double min_range_m, double max_range_m, Vec3f& end,
                                Vec3f& free_end) {
  if (!p_world.allFinite()) return PointKind::Skip;
  const Vec3 p = p_world.cast<double>();
  const Vec3 d = p - o;
  const double len = d.norm();
  if (!(len > 1e-9) || !std::isfinite(len) || len < min_range_m) return PointKind::Skip;
  if (len <= max_range_m) {
    end = (p + d * (kHitPushM / len)).cast<float>();
    free_end = (p - d * (std::min(kHitPushM, 0.5 * len) / len)).cast<float>();
    return PointKind::Hit;
  }
  end = free_end = (o + d * (max_range_m / len)).cast<float>();
  return PointKind::Clipped;
}

inline VoxelIndex voxel_of_point(const Vec3f& p, double inv_resolution) {
  return {fast_floor(double(p.x()) * inv_resolution), fast_floor(double(p.y()) * inv_resolution),
          fast_floor(double(p.z()) * inv_resolution)};
}

inline int offset_in_block(int32_t x, int32_t y, int32_t z) { return (x & 7) | ((y & 7) << 3) | ((z & 7) << 6); }
inline bool test_and_set(uint64_t* words, int offset) {
  const uint64_t bit = uint64_t(1) << (offset & 63);
  uint64_t& w = words[offset >> 6];
  const bool was = (w & bit) != 0;
  w |= bit;
  return was;
}

// DepthFreeSpaceRule::project_offset and free_before on N voxel centres of a
// row along x, in two passes: the projection of all 8 (the same
// arithmetic, branch-free so that it runs in SIMD lanes), then the depth test
// of those that project into the image.
class VoxelRowRule {
 public:
  VoxelRowRule(const Eigen::Matrix3d& Rt, const CameraIntrinsics& K, double min_range_m, double max_range_m)
      : r00_(Rt(0, 0)),
        r10_(Rt(1, 0)),
        r20_(Rt(2, 0)),
        fx_(K.fx),
        fy_(K.fy),
        cx_(K.cx),
        cy_(K.cy),
        w_(double(K.width)),
        h_(double(K.height)),
        min2_(min_range_m * min_range_m),
        max2_(max_range_m * max_range_m) {}

  // Bit x (< N) set when the centre at offset (dxs[x], dy, dz) is free; yz2 and
  // a_i as in DepthFreeSpaceRule::project_offset.
  template <int N>
  [[nodiscard]] uint32_t free_bits(const double* dxs, double yz2, double a0, double a1, double a2,
                                   DepthImageView depth) const {
    uint32_t bits = 0;
    for (int p = 0; p < N; p += 2) {
      const F64x2 dx = {dxs[p], dxs[p + 1]};
      const F64x2 r2 = dx * dx + yz2;
      const F64x2 z = r20_ * dx + a2;
      const F64x2 inv_z = 1.0 / z;
      const F64x2 uf = fx_ * ((r00_ * dx + a0) * inv_z) + cx_;
      const F64x2 vf = fy_ * ((r10_ * dx + a1) * inv_z) + cy_;
      const I64x2 ok = ~(r2 > max2_) & ~(r2 < min2_) & (z > 1e-9) & (uf >= 0.0) & (uf < w_) & (vf >= 0.0) & (vf < h_);
      for (int l = 0; l < 2; ++l) {
        // Branch-free: lanes that do not project read pixel (0, 0) and are dropped.
        const bool in = ok[l] != 0;
        const float d = depth.data[in ? size_t(int(vf[l])) * size_t(depth.width) + size_t(int(uf[l])) : 0];
        const bool free = (d > 0.0f) & (d < std::numeric_limits<float>::infinity()) & (z[l] < double(d));
        bits |= uint32_t(in & free) << (p + l);  // DepthFreeSpaceRule::free_before
      }
    }
    return bits;
  }

 private:
  double r00_, r10_, r20_, fx_, fy_, cx_, cy_, w_, h_, min2_, max2_;
};

}  // namespace

const char* to_string(VoxelState state) {
  switch (state) {
    case VoxelState::Unknown: return "unknown";
    case VoxelState::Free: return "free";
    case VoxelState::Occupied: return "occupied";
  }
  return "?";
}

Validation VoxelMapConfig::validate() const {
  auto bad = [](const char* f, const std::string& m) { return ConfigIssue{std::string("VoxelMap.") + f, m}; };
  auto num = [](double x) { return std::to_string(x); };
  if (!(resolution_m > 0.0) || !std::isfinite(resolution_m))
    return bad("resolution_m", "must be finite and > 0 (got " + num(resolution_m) + ")");
  if (!(p_hit > 0.5 && p_hit < 1.0)) return bad("p_hit", "must be in (0.5, 1) (got " + num(p_hit) + ")");
  if (!(p_miss > 0.0 && p_miss < 0.5)) return bad("p_miss", "must be in (0, 0.5) (got " + num(p_miss) + ")");
  if (!(p_min > 0.0 && p_min < 0.5)) return bad("p_min", "must be in (0, 0.5) (got " + num(p_min) + ")");
  if (!(p_max > 0.5 && p_max < 1.0)) return bad("p_max", "must be in (0.5, 1) (got " + num(p_max) + ")");
  if (!(p_occupied > 0.5 && p_occupied <= p_max))
    return bad("p_occupied", "must be in (0.5, p_max] (got " + num(p_occupied) + ")");
  if (!(max_range_m > 0.0) || !std::isfinite(max_range_m))
    return bad("max_range_m", "must be finite and > 0 (got " + num(max_range_m) + ")");
  if (max_range_m > 1024.0 * resolution_m)
    return bad("max_range_m", "must be <= 1024 * resolution_m (got " + num(max_range_m) + ")");
  if (!(min_range_m >= 0.0 && min_range_m < max_range_m))
    return bad("min_range_m", "must be in [0, max_range_m) (got " + num(min_range_m) + ")");
  return std::nullopt;
}

VoxelMap::VoxelMap(const Config& config) : config_(config) {
  ensure_valid(config_);
  geometry_ = GridGeometry(config_.resolution_m);
  l_hit_ = quantise(logit(config_.p_hit));
  l_miss_ = quantise(logit(config_.p_miss));
  l_min_ = quantise(logit(config_.p_min));
  l_max_ = quantise(logit(config_.p_max));
  l_occ_ = quantise(logit(config_.p_occupied));
}

VoxelMap VoxelMap::clone() const {
  VoxelMap out(config_);
  out.cells_ = cells_.clone();
  return out;
}

void VoxelMap::clear() {
  cells_.clear();
  update_.clear();
}

VoxelState VoxelMap::state(const VoxelIndex& v) const { return state_of(cells_.get(v)); }

float VoxelMap::log_odds(const VoxelIndex& v) const {
  const Cell c = cells_.get(v);
  return c == kUnknown ? 0.0f : float(c) / kScale;
}

size_t VoxelMap::num_occupied() const {
  size_t n = 0;
  for_each_occupied([&](const VoxelIndex&) { ++n; });
  return n;
}

size_t VoxelMap::num_known() const {
  size_t n = 0;
  for_each_known([&](const VoxelIndex&, float) { ++n; });
  return n;
}

size_t VoxelMap::occupancy_bytes() const {
  // BlockGrid::memory_bytes counts payloads exactly; add each block's
  // allocator chunk overhead (one heap allocation per block).
  using Block = BlockGrid<Cell>::Block;
  return cells_.memory_bytes() + cells_.num_blocks() * (heap_chunk_bytes(sizeof(Block)) - sizeof(Block));
}

double VoxelMap::bytes_per_allocated_voxel() const {
  const size_t n = num_allocated_voxels();
  return n == 0 ? 0.0 : double(occupancy_bytes()) / double(n);
}

size_t VoxelMap::memory_bytes() const {
  return occupancy_bytes() + vector_bytes(update_.became_occupied) + vector_bytes(update_.became_unoccupied) +
         vector_bytes(update_.became_free) + vector_bytes(last_points_) + vector_bytes(rays_) +
         vector_bytes(representatives_) + vector_bytes(column_terms_) + vector_bytes(hit_runs_) +
         vector_bytes(tile_max_depth_) + vector_bytes(tile_min_depth_) + vector_bytes(scratch_dir_) +
         vector_bytes(scratch_blocks_);
}

const OccupancyUpdate& VoxelMap::mark_occupied(std::span<const VoxelIndex> voxels) {
  update_.clear();
  for (const VoxelIndex& v : voxels) assign(cells_.at(v), l_max_, l_occ_, v, update_);
  return update_;
}

const OccupancyUpdate& VoxelMap::mark_free(std::span<const VoxelIndex> voxels) {
  update_.clear();
  for (const VoxelIndex& v : voxels) assign(cells_.at(v), l_min_, l_occ_, v, update_);
  return update_;
}

const OccupancyUpdate& VoxelMap::set_log_odds(const IndexBox& box, float log_odds) {
  update_.clear();
  if (box.empty()) return update_;
  TRAVEXPLORER_ASSERT(std::isfinite(log_odds), "log-odds must be finite");
  const Cell value = Cell(std::clamp(int(quantise(log_odds)), int(l_min_), int(l_max_)));
  const VoxelIndex b0 = BlockGrid<Cell>::block_of(box.min), b1 = BlockGrid<Cell>::block_of(box.max);
  for (int32_t bz = b0.z; bz <= b1.z; ++bz)
    for (int32_t by = b0.y; by <= b1.y; ++by)
      for (int32_t bx = b0.x; bx <= b1.x; ++bx) {
        auto& block = cells_.allocate_block({bx, by, bz});
        const int32_t x0 = std::max(box.min.x, bx << 3), x1 = std::min(box.max.x, (bx << 3) + 7);
        const int32_t y0 = std::max(box.min.y, by << 3), y1 = std::min(box.max.y, (by << 3) + 7);
        const int32_t z0 = std::max(box.min.z, bz << 3), z1 = std::min(box.max.z, (bz << 3) + 7);
        for (int32_t z = z0; z <= z1; ++z)
          for (int32_t y = y0; y <= y1; ++y)
            for (int32_t x = x0; x <= x1; ++x)
              assign(block.data[offset_in_block(x, y, z)], value, l_occ_, {x, y, z}, update_);
      }
  return update_;
}

// ---------------------------------------------------------------------------
// Integration, in passes over one call's points:
//  1. hits: integrate_depth back-projects each valid pixel (collect_hits) and
//     marks the voxel of its pushed point in per-block scratch bits
//     (consecutive repeats dropped, one directory lookup per change of block);
//     integrate_points records rays (add_point) and de-duplicates their end
//     voxels (dedup_ray_ends), the first ray into each being its representative.
//  2. free space: integrate_depth projects the voxels of the view frustum into
//     the image (carve_frustum, DepthFreeSpaceRule), whole blocks and octants
//     at once where their corners decide them; integrate_points casts one
//     3-D DDA ray per representative. Both set miss bits.
//  3. apply_scratch: one update per voxel, hits winning (miss & ~hit).
// The scratch bits live in 8^3-voxel blocks found through a dense directory
// over the call's block AABB (bounded by max_range_m), so marking a voxel is
// an array access, not a hash lookup.

void VoxelMap::begin_integration() {
  update_.clear();
  stats_ = IntegrationStats{};
  last_points_.clear();
  rays_.clear();
  ray_box_ = IndexBox{};
}

void VoxelMap::add_point(const Vec3f& p_world, const Vec3& origin_world) {
  Ray ray;
  Vec3f hit_end;
  const PointKind kind =
      classify_point(p_world, origin_world, config_.min_range_m, config_.max_range_m, hit_end, ray.end);
  if (kind == PointKind::Skip) return;
  ++stats_.valid_points;
  if (kind == PointKind::Hit) {
    ++stats_.hit_points;
    last_points_.push_back(p_world);
  } else {
    ++stats_.clipped_points;
  }
  ray.hit = kind == PointKind::Hit ? 1 : 0;
  ray.voxel = voxel_of_point(hit_end, 1.0 / geometry_.resolution_m());
  ray_box_.extend(ray.voxel);
  ray_box_.extend(voxel_of_point(ray.end, 1.0 / geometry_.resolution_m()));
  rays_.push_back(ray);
}

void VoxelMap::prepare_scratch(IndexBox box) {
  box.extend(ray_box_);
  dir_min_ = BlockGrid<Cell>::block_of(box.min);
  const VoxelIndex dir_max = BlockGrid<Cell>::block_of(box.max);
  dir_nx_ = dir_max.x - dir_min_.x + 1;
  dir_ny_ = dir_max.y - dir_min_.y + 1;
  dir_nz_ = dir_max.z - dir_min_.z + 1;
  scratch_dir_.assign(size_t(dir_nx_) * size_t(dir_ny_) * size_t(dir_nz_), kNoSlot);
  scratch_used_ = 0;
}

void VoxelMap::dedup_ray_ends() {
  representatives_.clear();
  VoxelIndex prev_voxel{INT32_MIN, INT32_MIN, INT32_MIN};
  uint32_t prev_hit = 2;
  for (uint32_t i = 0; i < uint32_t(rays_.size()); ++i) {
    const Ray& ray = rays_[i];
    if (ray.voxel == prev_voxel && ray.hit == prev_hit) continue;  // common: neighbour pixels
    prev_voxel = ray.voxel;
    prev_hit = ray.hit;
    const VoxelIndex v = ray.voxel;
    ScratchBlock& sb = scratch_blocks_[scratch_slot(BlockGrid<Cell>::block_of(v))];
    const int off = offset_in_block(v.x, v.y, v.z);
    if (!test_and_set(ray.hit ? sb.hit : sb.clip, off)) {
      representatives_.push_back(i);
      if (ray.hit) ++stats_.unique_hit_voxels;
    }
  }
}

uint32_t VoxelMap::scratch_slot(const VoxelIndex& block) {
  const size_t lin = (size_t(block.z - dir_min_.z) * size_t(dir_ny_) + size_t(block.y - dir_min_.y)) * size_t(dir_nx_) +
                     size_t(block.x - dir_min_.x);
  uint32_t& s = scratch_dir_[lin];
  if (s == kNoSlot) {
    if (scratch_used_ == scratch_blocks_.size()) scratch_blocks_.emplace_back();
    ScratchBlock& b = scratch_blocks_[scratch_used_];
    std::memset(b.hit, 0, sizeof(b.hit) + sizeof(b.miss) + sizeof(b.clip));
    b.block = block;
    s = uint32_t(scratch_used_++);
  }
  return s;
}

void VoxelMap::cast_free_ray(const Vec3& o, const Ray& ray) {
  // Amanatides-Woo traversal from the origin voxel to the end voxel, stepping
  // exactly |di|+|dj|+|dk| times so rounding can never overshoot the end.
  const double r = geometry_.resolution_m();
  const VoxelIndex start = geometry_.index_of(o);
  const VoxelIndex end = voxel_of_point(ray.end, 1.0 / r);
  const Vec3 e = ray.end.cast<double>();
  const Vec3 d = e - o;
  int32_t c[3] = {start.x, start.y, start.z};
  const int32_t last[3] = {end.x, end.y, end.z};
  int step[3];
  int remaining[3];
  double t_max[3], t_delta[3];
  constexpr double kInf = std::numeric_limits<double>::infinity();
  for (int a = 0; a < 3; ++a) {
    remaining[a] = std::abs(last[a] - c[a]);
    step[a] = last[a] > c[a] ? 1 : -1;
    if (remaining[a] == 0 || d[a] == 0.0) {
      t_max[a] = kInf;
      t_delta[a] = kInf;
      if (remaining[a] != 0) t_max[a] = 0.0;  // degenerate (rounding): still step there
      continue;
    }
    const double boundary = (double(c[a]) + (step[a] > 0 ? 1.0 : 0.0)) * r;
    t_max[a] = (boundary - o[a]) / d[a];
    t_delta[a] = r / std::abs(d[a]);
  }
  // Every voxel from the origin's to the free end's, both included (a hit
  // voxel among them keeps its hit: apply_scratch applies miss & ~hit).
  const int marked = remaining[0] + remaining[1] + remaining[2] + 1;
  stats_.ray_steps += size_t(marked);
  if (marked == 0) return;

  VoxelIndex cur_block{c[0] >> kBlockBits, c[1] >> kBlockBits, c[2] >> kBlockBits};
  uint64_t* miss = scratch_blocks_[scratch_slot(cur_block)].miss;
  miss[offset_in_block(c[0], c[1], c[2]) >> 6] |= uint64_t(1) << (offset_in_block(c[0], c[1], c[2]) & 63);
  for (int n = 1; n < marked; ++n) {
    int a = t_max[0] < t_max[1] ? (t_max[0] < t_max[2] ? 0 : 2) : (t_max[1] < t_max[2] ? 1 : 2);
    c[a] += step[a];
    if (--remaining[a] == 0) {
      t_max[a] = kInf;
    } else {
      t_max[a] += t_delta[a];
    }
    const int32_t ba = c[a] >> kBlockBits;
    const int32_t cb = a == 0 ? cur_block.x : (a == 1 ? cur_block.y : cur_block.z);
    if (ba != cb) {
      cur_block = {c[0] >> kBlockBits, c[1] >> kBlockBits, c[2] >> kBlockBits};
      miss = scratch_blocks_[scratch_slot(cur_block)].miss;
    }
    const int off = offset_in_block(c[0], c[1], c[2]);
    miss[off >> 6] |= uint64_t(1) << (off & 63);
  }
}

void VoxelMap::apply_scratch() {
  // Per block and 64-voxel word: the hits, then the misses that are not hits,
  // each in offset order (the order of the change lists). A cell is stored
  // unconditionally; `changed` collects the voxels whose value moved, and
  // the block's changed x, y and z values extend the updated AABB once.
  const int l_min = l_min_, l_max = l_max_, l_occ = l_occ_;
  for (size_t s = 0; s < scratch_used_; ++s) {
    const ScratchBlock& sb = scratch_blocks_[s];
    uint64_t any = 0;
    for (int w = 0; w < 8; ++w) any |= sb.hit[w] | sb.miss[w];
    if (any == 0) continue;  // only a clipped-end marker
    Cell* cells = cells_.allocate_block(sb.block).data.data();
    uint32_t z_mask = 0;
    uint64_t xy_mask = 0;  // bit y * 8 + x: some changed voxel at (x, y)
    for (int w = 0; w < 8; ++w) {
      uint64_t changed = 0;
      const auto update = [&](uint64_t bits, int delta) {
        for (; bits != 0; bits &= bits - 1) {
          const int bit = std::countr_zero(bits);
          const int off = w * 64 + bit;
          const int old = cells[off];
          const int value = std::clamp((old == kUnknown ? 0 : old) + delta, l_min, l_max);
          cells[off] = Cell(value);
          changed |= uint64_t(value != old) << bit;                 // an unknown cell always changes
          const bool occ = value >= l_occ, was_occ = old >= l_occ;  // kUnknown < l_occ
          if (occ != was_occ || old == kUnknown) [[unlikely]] {
            const VoxelIndex v = BlockGrid<Cell>::voxel_of(sb.block, off);
            if (occ != was_occ)
              (occ ? update_.became_occupied : update_.became_unoccupied).push_back(v);
            else
              update_.became_free.push_back(v);
          }
        }
      };
      update(sb.hit[w], l_hit_);
      update(sb.miss[w] & ~sb.hit[w], l_miss_);
      if (changed != 0) z_mask |= 1u << w;
      xy_mask |= changed;
    }
    if (z_mask == 0) continue;
    uint32_t x_mask = 0, y_mask = 0;
    for (int y = 0; y < 8; ++y) {
      const uint32_t row = uint32_t(xy_mask >> (8 * y)) & 0xFFu;
      x_mask |= row;
      if (row != 0) y_mask |= 1u << y;
    }
    const VoxelIndex base{sb.block.x << kBlockBits, sb.block.y << kBlockBits, sb.block.z << kBlockBits};
    update_.updated.extend(
        {base.x + std::countr_zero(x_mask), base.y + std::countr_zero(y_mask), base.z + std::countr_zero(z_mask)});
    update_.updated.extend({base.x + 31 - std::countl_zero(x_mask), base.y + 31 - std::countl_zero(y_mask),
                            base.z + 31 - std::countl_zero(z_mask)});
  }
}

VoxelMap::BoxProjection VoxelMap::project_box(const Eigen::Matrix3d& Rt, const Vec3& o, const CameraIntrinsics& K,
                                              const VoxelIndex& lo, int n) const {
  // The 8 corners of the cube spanned by the centres of voxels lo .. lo + n - 1.
  const double r = geometry_.resolution_m();
  const double hi = double(n) - 0.5;
  BoxProjection p;
  p.zmin = std::numeric_limits<double>::infinity();
  p.umin = p.vmin = p.zmin;
  p.umax = p.vmax = p.zmax = -p.zmin;
  p.r2max = 0.0;
  for (int k = 0; k < 8; ++k) {
    const Vec3 corner((double(lo.x) + ((k & 1) ? hi : 0.5)) * r, (double(lo.y) + ((k & 2) ? hi : 0.5)) * r,
                      (double(lo.z) + ((k & 4) ? hi : 0.5)) * r);
    const Vec3 rel = corner - o;
    const Vec3 pc = Rt * rel;
    if (pc.z() <= 1e-6) {  // straddles the camera plane: no bound
      p.in_front = false;
      return p;
    }
    const double u = K.fx * pc.x() / pc.z() + K.cx, v = K.fy * pc.y() / pc.z() + K.cy;
    p.zmin = std::min(p.zmin, pc.z());
    p.zmax = std::max(p.zmax, pc.z());
    p.r2max = std::max(p.r2max, rel.squaredNorm());
    p.umin = std::min(p.umin, u);
    p.umax = std::max(p.umax, u);
    p.vmin = std::min(p.vmin, v);
    p.vmax = std::max(p.vmax, v);
  }
  p.in_front = true;
  return p;
}

// Margins of the box tests below: they exceed the rounding of the per-voxel
// arithmetic (DepthFreeSpaceRule::project_offset) by orders of magnitude for
// boxes at least kMinZ in front of the camera, so a box found all free (or
// none free) gets exactly the bits the per-voxel test would give it.
namespace {
constexpr double kPixelMargin = 0.01, kDepthMargin = 1e-6, kRange2Margin = 1e-6, kMinZ = 0.01;
}  // namespace

bool VoxelMap::box_all_free(const BoxProjection& p, const CameraIntrinsics& K, const Vec3& o, const VoxelIndex& lo,
                            int n) const {
  // Every centre projects inside the corners' rectangle (a perspective
  // projection maps the cube onto the convex hull of the corners' images) at
  // a z-depth of at most zmax; all are free when the rectangle lies inside
  // the image, every pixel of its tiles is valid and deeper than zmax, and
  // every centre is within range.
  if (!p.in_front || p.zmin < kMinZ) return false;
  const double u0 = p.umin - kPixelMargin, u1 = p.umax + kPixelMargin;
  const double v0 = p.vmin - kPixelMargin, v1 = p.vmax + kPixelMargin;
  if (u0 < 0.0 || v0 < 0.0 || u1 >= double(K.width) || v1 >= double(K.height)) return false;
  if (!(p.r2max + kRange2Margin <= config_.max_range_m * config_.max_range_m)) return false;
  if (config_.min_range_m > 0.0) {
    // Distance^2 from the origin to the cube of centres.
    const double r = geometry_.resolution_m();
    const int32_t l[3] = {lo.x, lo.y, lo.z};
    double d2 = 0.0;
    for (int a = 0; a < 3; ++a) {
      const double c0 = (double(l[a]) + 0.5) * r, c1 = (double(l[a]) + double(n) - 0.5) * r;
      const double d = std::max({c0 - o[a], 0.0, o[a] - c1});
      d2 += d * d;
    }
    if (!(d2 >= config_.min_range_m * config_.min_range_m + kRange2Margin)) return false;
  }
  const double zlimit = p.zmax + kDepthMargin;
  for (int tv = int(v0) >> 3, tv1 = int(v1) >> 3; tv <= tv1; ++tv)
    for (int tu = int(u0) >> 3, tu1 = int(u1) >> 3; tu <= tu1; ++tu)
      if (!(double(tile_min_depth_[size_t(tv) * size_t(tiles_x_) + size_t(tu)]) > zlimit)) return false;
  return true;
}

bool VoxelMap::box_none_free(const BoxProjection& p, const CameraIntrinsics& K) const {
  // No centre projects into the image, or none is in front of a valid depth
  // of the tiles its rectangle touches.
  if (!p.in_front || p.zmin < kMinZ) return false;
  const double u0 = p.umin - kPixelMargin, u1 = p.umax + kPixelMargin;
  const double v0 = p.vmin - kPixelMargin, v1 = p.vmax + kPixelMargin;
  if (u1 < 0.0 || v1 < 0.0 || u0 >= double(K.width) || v0 >= double(K.height)) return true;
  const int tu0 = int(std::max(u0, 0.0)) >> 3, tu1 = int(std::min(u1, double(K.width - 1))) >> 3;
  const int tv0 = int(std::max(v0, 0.0)) >> 3, tv1 = int(std::min(v1, double(K.height - 1))) >> 3;
  const double zlimit = p.zmin - kDepthMargin;
  for (int tv = tv0; tv <= tv1; ++tv)
    for (int tu = tu0; tu <= tu1; ++tu)
      if (double(tile_max_depth_[size_t(tv) * size_t(tiles_x_) + size_t(tu)]) > zlimit) return false;
  return true;
}

bool VoxelMap::behind_all_surfaces(const BoxProjection& p, const CameraIntrinsics& K) const {
  // A block none of whose voxels is free: no pixel in the corners' rectangle
  // is valid, or the smallest z is beyond every valid depth there.
  if (!p.in_front) return false;
  if (p.umax < 0.0 || p.vmax < 0.0 || p.umin >= double(K.width) || p.vmin >= double(K.height)) return true;
  const int u0 = int(std::max(p.umin, 0.0)) >> 3, u1 = int(std::min(p.umax, double(K.width - 1))) >> 3;
  const int v0 = int(std::max(p.vmin, 0.0)) >> 3, v1 = int(std::min(p.vmax, double(K.height - 1))) >> 3;
  float dmax = -1.0f;
  for (int tv = v0; tv <= v1; ++tv)
    for (int tu = u0; tu <= u1; ++tu)
      dmax = std::max(dmax, tile_max_depth_[size_t(tv) * size_t(tiles_x_) + size_t(tu)]);
  return dmax <= 0.0f || p.zmin >= double(dmax);
}

void VoxelMap::carve_frustum(const DepthFreeSpaceRule& rule, const CameraIntrinsics& K, DepthImageView depth,
                             const IndexBox& frustum) {
  // Visit the 8^3 blocks of the frustum's box; skip a block when its
  // bounding sphere (around its voxel centres) is beyond max range, behind
  // the camera, outside one of the four image-side planes or behind all
  // surfaces; mark it whole when its voxels are all free; otherwise do the
  // same per 4^3 octant and test each voxel centre of the octants left with
  // the rule.
  const double r = geometry_.resolution_m();
  const double block_radius = 3.5 * r * std::sqrt(3.0) + 1e-9;
  const Eigen::Matrix3d& Rt = rule.R_camera_world();
  const Vec3& o = rule.origin();
  const double max_reach = config_.max_range_m + block_radius;
  // Inward normals of the side planes in the camera frame (u >= 0, u < W, v >= 0, v < H).
  Vec3 normals[4] = {Vec3(1.0, 0.0, K.cx / K.fx), Vec3(-1.0, 0.0, (K.width - K.cx) / K.fx), Vec3(0.0, 1.0, K.cy / K.fy),
                     Vec3(0.0, -1.0, (K.height - K.cy) / K.fy)};
  for (Vec3& n : normals) n.normalize();
  const VoxelRowRule row(Rt, K, config_.min_range_m, config_.max_range_m);
  const VoxelIndex b0 = BlockGrid<Cell>::block_of(frustum.min), b1 = BlockGrid<Cell>::block_of(frustum.max);
  for (int32_t bz = b0.z; bz <= b1.z; ++bz)
    for (int32_t by = b0.y; by <= b1.y; ++by)
      for (int32_t bx = b0.x; bx <= b1.x; ++bx) {
        const Vec3 centre((double(bx * 8) + 4.0) * r, (double(by * 8) + 4.0) * r, (double(bz * 8) + 4.0) * r);
        const Vec3 rel = centre - o;
        if (rel.norm() > max_reach) continue;
        const Vec3 pc = Rt * rel;
        if (pc.z() < -block_radius) continue;
        if (normals[0].dot(pc) < -block_radius || normals[1].dot(pc) < -block_radius ||
            normals[2].dot(pc) < -block_radius || normals[3].dot(pc) < -block_radius)
          continue;
        const VoxelIndex lo{bx * 8, by * 8, bz * 8};
        const BoxProjection bp = project_box(Rt, o, K, lo, 8);
        if (behind_all_surfaces(bp, K)) continue;
        uint64_t bits[8] = {0, 0, 0, 0, 0, 0, 0, 0};
        if (box_all_free(bp, K, o, lo, 8)) {
          ++stats_.blocks_free;
          for (uint64_t& w : bits) w = ~uint64_t(0);
        } else {
          ++stats_.blocks_tested;
          // Voxel centre offsets from the camera, x-dependent parts per column.
          double dxs[8];
          for (int x = 0; x < 8; ++x) dxs[x] = (double(lo.x + x) + 0.5) * r - o.x();
          for (int oct = 0; oct < 8; ++oct) {
            const int ox = (oct & 1) * 4, oy = (oct & 2) * 2, oz = (oct & 4);
            const VoxelIndex olo{lo.x + ox, lo.y + oy, lo.z + oz};
            const BoxProjection op = project_box(Rt, o, K, olo, 4);
            if (box_none_free(op, K)) continue;
            if (box_all_free(op, K, o, olo, 4)) {
              for (int z = oz; z < oz + 4; ++z) bits[z] |= uint64_t(0x0F0F0F0Fu) << (ox + 8 * oy);
              continue;
            }
            stats_.voxels_tested += 64;
            for (int z = oz; z < oz + 4; ++z) {
              const double dz = (double(lo.z + z) + 0.5) * r - o.z();
              for (int y = oy; y < oy + 4; ++y) {
                const double dy = (double(lo.y + y) + 0.5) * r - o.y();
                const double yz2 = dy * dy + dz * dz;
                const double a0 = Rt(0, 1) * dy + Rt(0, 2) * dz, a1 = Rt(1, 1) * dy + Rt(1, 2) * dz,
                             a2 = Rt(2, 1) * dy + Rt(2, 2) * dz;
                bits[z] |= uint64_t(row.free_bits<4>(dxs + ox, yz2, a0, a1, a2, depth)) << (y * 8 + ox);
              }
            }
          }
        }
        uint64_t any = 0;
        for (uint64_t w : bits) any |= w;
        if (any == 0) continue;
        uint64_t* miss = scratch_blocks_[scratch_slot({bx, by, bz})].miss;
        for (int w = 0; w < 8; ++w) miss[w] |= bits[w];
      }
}

const OccupancyUpdate& VoxelMap::integrate_points(std::span<const Vec3f> points_world, const Vec3& origin_world) {
  const double limit = double(kMaxIndex - 2 * 1024) * geometry_.resolution_m();
  if (!origin_world.allFinite() || origin_world.cwiseAbs().maxCoeff() > limit)
    throw InputError("VoxelMap::integrate_points: origin must be finite and within +-" + std::to_string(limit) + " m");
  begin_integration();
  for (const Vec3f& p : points_world) add_point(p, origin_world);
  if (rays_.empty()) return update_;
  IndexBox origin_box;
  origin_box.extend(geometry_.index_of(origin_world));
  prepare_scratch(origin_box);
  dedup_ray_ends();
  stats_.rays_cast = representatives_.size();
  for (uint32_t i : representatives_) cast_free_ray(origin_world, rays_[i]);
  apply_scratch();
  return update_;
}

bool VoxelMap::collect_hits(DepthImageView depth, const CameraIntrinsics& K, const Pose& T_world_camera,
                            const IndexBox& frustum) {
  // Same per-pixel arithmetic as depth_ray_point_world with the parts that
  // depend on one pixel coordinate hoisted: dir = c0 x + (c1 y + c2), with
  // c0 x and x^2 per column, c1 y + c2 and y^2 + 1 per row. Each 8x8-pixel
  // tile keeps its largest valid depth and its smallest depth (0 when it has
  // an invalid pixel) for classify_block.
  const int W = K.width, H = K.height;
  const Vec3 o = T_world_camera.translation();
  const auto Rw = T_world_camera.linear();
  const Vec3 c0 = Rw.col(0), c1 = Rw.col(1), c2 = Rw.col(2);
  column_terms_.resize(size_t(W) * 4);
  for (int u = 0; u < W; ++u) {
    const double x = (double(u) + 0.5 - K.cx) / K.fx;
    double* t = column_terms_.data() + size_t(u) * 4;
    t[0] = c0.x() * x;
    t[1] = c0.y() * x;
    t[2] = c0.z() * x;
    t[3] = x * x;
  }
  tiles_x_ = (W + 7) / 8;
  tiles_y_ = (H + 7) / 8;
  tile_max_depth_.assign(size_t(tiles_x_) * size_t(tiles_y_), -1.0f);
  tile_min_depth_.assign(size_t(tiles_x_) * size_t(tiles_y_), std::numeric_limits<float>::infinity());
  const size_t num_pixels = size_t(W) * size_t(H);
  last_points_.resize(num_pixels);
  hit_runs_.resize(size_t(W) + 1);
  Vec3f* points = last_points_.data();
  VoxelIndex* runs = hit_runs_.data();
  size_t num_points = 0, num_clipped = 0, num_near = 0;
  VoxelIndex cached_block{INT32_MIN, INT32_MIN, INT32_MIN};
  uint64_t* hit_bits = nullptr;
  const double inv_res = 1.0 / geometry_.resolution_m();
  const double min2 = config_.min_range_m * config_.min_range_m, max2 = config_.max_range_m * config_.max_range_m;
  const double oz = o.z();
  uint64_t prev_xy = 0;  // with prev_z = INT32_MIN (no voxel of the frustum box): the first hit differs
  int32_t prev_z = INT32_MIN;
  const F64x2 oxy = {o.x(), o.y()};
  constexpr float kInfF = std::numeric_limits<float>::infinity();
  for (int v = 0; v < H; ++v) {
    const float* row = depth.data + size_t(v) * size_t(W);
    const double y = (double(v) + 0.5 - K.cy) / K.fy;
    const Vec3 base = c1 * y + c2 * 1.0;
    const F64x2 bxy = {base.x(), base.y()};
    const double bz = base.z();
    const double yy1 = y * y + 1.0;
    float* tmax_row = tile_max_depth_.data() + size_t(v / 8) * size_t(tiles_x_);
    float* tmin_row = tile_min_depth_.data() + size_t(v / 8) * size_t(tiles_x_);
    size_t num_runs = 0;
    for (int tu = 0; tu < tiles_x_; ++tu) {
      float tmax = tmax_row[tu], tmin = tmin_row[tu];
      const int u_end = std::min(W, tu * 8 + 8);
      for (int u = tu * 8; u < u_end; ++u) {
        const float zf = row[u];
        if (!(zf > 0.0f) || !(zf < kInfF)) {  // NaN, inf, 0, < 0
          tmin = 0.0f;
          continue;
        }
        tmax = std::max(tmax, zf);
        tmin = std::min(tmin, zf);
        const double* ct = column_terms_.data() + size_t(u) * 4;
        const double z = double(zf);
        const double range2 = z * z * (ct[3] + yy1);  // |p - o|^2 = z^2 |ray|^2
        if (range2 < min2) {
          ++num_near;
          continue;
        }
        if (range2 > max2) {
          ++num_clipped;  // carves free space only (carve_frustum)
          continue;
        }
        // x and y in the two lanes of one SIMD register, z alone.
        const F64x2 dxy = F64x2{ct[0], ct[1]} + bxy;
        const double dz = ct[2] + bz;
        const F32x2 pxy = __builtin_convertvector(oxy + dxy * z, F32x2);
        Vec3f& point = points[num_points++];
        std::memcpy(point.data(), &pxy, sizeof(pxy));
        point.z() = float(oz + dz * z);
        const double zp = z + kHitPushM;
        const I32x2 hxy = floor_lanes((oxy + dxy * zp) * inv_res);
        const int32_t hz = fast_floor((oz + dz * zp) * inv_res);
        uint64_t xy = 0;
        std::memcpy(&xy, &hxy, sizeof(xy));
        // Kept only where it differs from the previous hit.
        VoxelIndex& run = runs[num_runs];
        std::memcpy(&run.x, &xy, sizeof(xy));
        run.z = hz;
        num_runs += (xy != prev_xy) | (hz != prev_z);
        prev_xy = xy;
        prev_z = hz;
      }
      tmax_row[tu] = tmax;
      tmin_row[tu] = tmin;
    }
    // The row's distinct consecutive hit voxels into the scratch bits, one
    // directory lookup per change of block.
    for (size_t i = 0; i < num_runs; ++i) {
      const VoxelIndex hv = runs[i];
      TRAVEXPLORER_ASSERT(frustum.contains(hv), "hit outside the frustum box");
      const VoxelIndex b = BlockGrid<Cell>::block_of(hv);
      if (!(b == cached_block)) {
        hit_bits = scratch_blocks_[scratch_slot(b)].hit;
        cached_block = b;
      }
      if (!test_and_set(hit_bits, offset_in_block(hv.x, hv.y, hv.z))) ++stats_.unique_hit_voxels;
    }
  }
  last_points_.resize(num_points);
  stats_.hit_points = num_points;
  stats_.clipped_points = num_clipped;
  stats_.valid_points = num_points + num_clipped;
  return num_points + num_clipped + num_near > 0;
}

const OccupancyUpdate& VoxelMap::integrate_depth(DepthImageView depth, const CameraIntrinsics& K,
                                                 const Pose& T_world_camera) {
  ensure_valid_pose(T_world_camera, "VoxelMap::integrate_depth");
  if (Validation issue = K.validate()) throw InputError("VoxelMap::integrate_depth: " + issue->what());
  if (depth.width != K.width || depth.height != K.height || depth.data == nullptr)
    throw InputError("VoxelMap::integrate_depth: depth image is " + std::to_string(depth.width) + "x" +
                     std::to_string(depth.height) + (depth.data ? "" : " (null data)") + ", intrinsics expect " +
                     std::to_string(K.width) + "x" + std::to_string(K.height));
  const Vec3 o = T_world_camera.translation();
  const double limit = double(kMaxIndex - 2 * 1024) * geometry_.resolution_m();
  if (o.cwiseAbs().maxCoeff() > limit)
    throw InputError("VoxelMap::integrate_depth: camera position must be within +-" + std::to_string(limit) + " m");
  begin_integration();
  // The box of the pyramid from the camera to z = max range through the image
  // corners (it contains every voxel within max range that projects into the
  // image, and every hit), clipped to the max-range cube, plus a voxel margin
  // for the hit push.
  const double R = config_.max_range_m;
  IndexBox frustum;
  frustum.extend(geometry_.index_of(o));
  for (double cu : {0.0, double(K.width)})
    for (double cv : {0.0, double(K.height)}) {
      const Vec3 corner_camera((cu - K.cx) / K.fx * R, (cv - K.cy) / K.fy * R, R);
      frustum.extend(geometry_.index_of(Vec3(T_world_camera * corner_camera)));
    }
  const VoxelIndex lo = geometry_.index_of(Vec3(o - Vec3::Constant(R)));
  const VoxelIndex hi = geometry_.index_of(Vec3(o + Vec3::Constant(R)));
  frustum.min = {std::max(frustum.min.x, lo.x), std::max(frustum.min.y, lo.y), std::max(frustum.min.z, lo.z)};
  frustum.max = {std::min(frustum.max.x, hi.x), std::min(frustum.max.y, hi.y), std::min(frustum.max.z, hi.z)};
  frustum = frustum.expanded(2, 2, 2);
  prepare_scratch(frustum);

  // Hits: the voxel of every valid pixel's pushed point within range, in
  // pixel order, de-duplicated into the scratch bits.
  const bool any_valid = collect_hits(depth, K, T_world_camera, frustum);
  if (!any_valid) return update_;
  carve_frustum(DepthFreeSpaceRule(K, T_world_camera, config_.min_range_m, R), K, depth, frustum);
  apply_scratch();
  return update_;
}

}  // namespace travexplorer
