#pragma once
/// Small deterministic random number generator shared by the simulator and the
/// solvers: the same seed gives the same sequence on every platform and
/// standard library (std::*_distribution are implementation-defined, so they
/// are not used).

#include <cmath>
#include <cstdint>
#include <numbers>

namespace travexplorer {

/// xoshiro256** seeded through splitmix64. Not thread-safe; one per user.
class Rng {
 public:
  /// Seeds the state deterministically from `seed`.
  explicit Rng(uint64_t seed = 0) { reseed(seed); }
  /// Restarts the sequence from `seed`.
  void reseed(uint64_t seed) {
    for (uint64_t& s : s_) s = splitmix64(seed);
  }
  /// Next 64 random bits.
  uint64_t next_u64() {
    const uint64_t result = rotl(s_[1] * 5, 7) * 9;
    const uint64_t t = s_[1] << 17;
    s_[2] ^= s_[0];
    s_[3] ^= s_[1];
    s_[1] ^= s_[2];
    s_[0] ^= s_[3];
    s_[2] ^= t;
    s_[3] = rotl(s_[3], 45);
    return result;
  }
  /// Uniform in [0, 1).
  double uniform() { return double(next_u64() >> 11) * 0x1.0p-53; }
  /// Uniform in [lo, hi).
  double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }
  /// Uniform integer in [lo, hi] (inclusive).
  int uniform_int(int lo, int hi) {
    const uint64_t span = uint64_t(int64_t(hi) - lo + 1);
    return int(int64_t(lo) + int64_t(next_u64() % span));
  }
  /// Uniform integer in [0, bound) from the high bits, for bound > 0.
  int below(int bound) { return int((next_u64() >> 33) % uint64_t(bound)); }
  /// True with probability p.
  bool bernoulli(double p) { return uniform() < p; }
  /// Standard normal sample (Box-Muller).
  double normal() {
    double u1 = uniform();
    while (u1 <= 1e-300) u1 = uniform();
    const double u2 = uniform();
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * std::numbers::pi * u2);
  }

 private:
  static uint64_t rotl(uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }
  static uint64_t splitmix64(uint64_t& x) {
    uint64_t z = (x += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  }
  uint64_t s_[4];
};

}  // namespace travexplorer
