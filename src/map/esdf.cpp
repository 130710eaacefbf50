#include "travexplorer/map/esdf.hpp"

#include <cmath>
#include <limits>
#include <string>

namespace travexplorer {

namespace {
constexpr int32_t kTile = 96;  // inner tile edge, voxels: bounds the scratch memory

int32_t floor_div8(int32_t v) { return v >> 3; }

// 1-D lower envelope of parabolas (Felzenszwalb & Huttenlocher, "Distance
// transforms of sampled functions"): out[i] = min(cap, min_p f[p] + (q0 + i - p)^2)
// for the queries q0 .. q0 + n_out - 1; entries f[p] >= cap are absent.
void lower_envelope(const int32_t* f, int32_t n, int32_t q0, int32_t n_out, int32_t cap, int32_t* v,
                    double* z, uint16_t* out, ptrdiff_t out_stride) {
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

Esdf::Esdf(const Config& config, const GridGeometry& geometry)
    : config_(config), geometry_(geometry), field_(0) {
  if (Validation issue = config_.validate(geometry_.resolution_m())) throw ConfigError(*issue);
  const double rho = config_.max_distance_m / geometry_.resolution_m();
  cap_vox_ = int32_t(std::ceil(rho - 1e-9));
  cap_sq_ = uint16_t(std::ceil(rho * rho - 1e-9));
  field_ = BlockGrid<uint16_t>(cap_sq_);
  distance_table_.resize(size_t(cap_sq_) + 1);
  for (size_t k = 0; k <= cap_sq_; ++k)
    distance_table_[k] = k == cap_sq_ ? config_.max_distance_m
                                      : std::min(config_.max_distance_m, std::sqrt(double(k)) * geometry_.resolution_m());
}

const EsdfUpdate& Esdf::update(const IncrementalInflator& inflator, const InflationUpdate& inflation) {
  TRAVEXPLORER_ASSERT(inflator.geometry().resolution_m() == geometry_.resolution_m(),
                      "inflator and ESDF resolutions differ");
  update_.clear();
  if (inflation.updated.empty()) return update_;
  // A voxel's capped distance can change only within cap_vox_ of a changed
  // voxel (d^2 < D implies |d|_inf <= cap_vox_).
  const IndexBox inner = inflation.updated.expanded(cap_vox_, cap_vox_, cap_vox_);
  update_.recomputed = inner;
  recompute(inflator, inner, true);
  return update_;
}

void Esdf::compute_full(const IncrementalInflator& inflator, const IndexBox& domain) {
  TRAVEXPLORER_ASSERT(inflator.geometry().resolution_m() == geometry_.resolution_m(),
                      "inflator and ESDF resolutions differ");
  update_.clear();
  field_.clear();
  field_cache_.reset();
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
        recompute_tile(inflator, tile, record);
      }
}

// Exact squared EDT of O_inf on `inner`, from obstacles in `inner` padded by
// the cap. Pass order x, y, z; each pass keeps only what the next one needs
// (inner x after the x pass, inner y after the y pass).
void Esdf::recompute_tile(const IncrementalInflator& inflator, const IndexBox& inner, bool record) {
  const int32_t R = cap_vox_;
  const int32_t D = cap_sq_;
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
  env_v_.resize(n_max);
  env_z_.resize(n_max);
  env_f_.resize(n_max);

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
      for (int32_t yo = 0; yo < oy; ++yo) env_f_[size_t(yo)] = col[yo];
      lower_envelope(env_f_.data(), oy, R, iy, D, env_v_.data(), env_z_.data(),
                     &pass_y_[size_t(xi) * oz + zo], ptrdiff_t(ix) * oz);  // element (yi, xi, zo)
    }
  // Pass z, then write the inner box.
  std::vector<uint16_t>& column = pass_x_;  // reuse: one z column of results
  for (int32_t yi = 0; yi < iy; ++yi)
    for (int32_t xi = 0; xi < ix; ++xi) {
      const uint16_t* col = &pass_y_[(size_t(yi) * ix + xi) * oz];
      for (int32_t zo = 0; zo < oz; ++zo) env_f_[size_t(zo)] = col[zo];
      lower_envelope(env_f_.data(), oz, R, iz, D, env_v_.data(), env_z_.data(), column.data(), 1);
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
