#pragma once
/// Procedural multi-floor buildings, deterministic from a seed: floors 3.0 m
/// apart, rooms joined by doors, HM3D furniture where it belongs plus
/// distractors, and stairs (straight, L-shaped with a landing, U-shaped
/// switchback; some open, without side walls) through openings in the slabs.

#include <cstdint>
#include <string>
#include <vector>

#include "travexplorer/core/error.hpp"
#include "travexplorer/sim/scene.hpp"

namespace travexplorer::sim {

/// Kind of a generated staircase. All are labelled category "stairs".
enum class StairKind { kStraight, kLShaped, kUShaped };

/// Name of a stair kind: "straight", "l_shaped", "u_shaped".
[[nodiscard]] const char* to_string(StairKind kind);

/// Ground truth of one generated staircase between two adjacent floors.
struct StairInfo {
  StairKind kind = StairKind::kStraight;
  bool open = false;            ///< no side walls and no parapet around the opening
  int lower_floor = 0;          ///< the stair connects lower_floor and lower_floor + 1
  int instance_id = -1;         ///< the "stairs" instance (treads and landings)
  int num_risers = 0;           ///< risers from the lower floor to the upper floor (incl. the last one up to the slab)
  int risers_first_flight = 0;  ///< risers up to the landing (L/U), num_risers for straight
  double riser_m = 0;           ///< floor_to_floor / num_risers
  double tread_m = 0;           ///< horizontal depth of one tread
  double width_m = 0;           ///< clear width of a flight
  /// Walking centre line: approach point on the lower floor, the landing
  /// centre(s), arrival point on the upper floor. z is the support height.
  /// Consecutive segments are axis-aligned.
  std::vector<Vec3> path;
  std::vector<Rect2> slab_openings;  ///< holes cut into the upper floor's slab
  Rect2 footprint;                   ///< xy extent of treads and landings
};

/// Settings of generate_building(). Zero / empty fields are drawn from the seed.
struct BuildingConfig {
  int num_floors = 0;             ///< 1..3; 0 draws it from the seed
  double floor_to_floor_m = 3.0;  ///< storey height (floor top to floor top)
  double slab_thickness_m = 0.2;  ///< floor slab; ceiling height = floor_to_floor - slab
  /// Stair kind per floor transition (size num_floors - 1); empty draws them.
  std::vector<StairKind> stair_kinds;
  /// Index of the stair that is open (no side walls); -1 draws one, so every
  /// building with stairs has at least one open stair; -2 makes none open.
  int open_stair = -1;
  /// Also make every other stair open (for tests of the open variants).
  bool all_stairs_open = false;
  [[nodiscard]] Validation validate() const;
};

/// A generated building: the scene plus the ground truth the generator knows.
struct Building {
  Scene scene;
  std::vector<StairInfo> stairs;
  int num_floors = 1;
  double floor_to_floor_m = 3.0;
  double slab_thickness_m = 0.2;
  Rect2 footprint;  ///< outer extent of the exterior walls
  uint64_t seed = 0;
  /// Height of the walking surface of `floor`.
  [[nodiscard]] double floor_z(int floor) const { return floor * floor_to_floor_m; }
  /// Floor index whose walking surface is nearest to `z_m`.
  [[nodiscard]] int floor_of(double z_m) const;
};

/// Generates a building from `seed`; the same (config, seed) always gives the
/// same scene (Scene::hash). Throws ConfigError on an invalid config.
[[nodiscard]] Building generate_building(const BuildingConfig& config, uint64_t seed);

}  // namespace travexplorer::sim
