#pragma once
/// Scene model of the simulator: one triangle soup where every triangle
/// carries an instance id; every instance has an open-vocabulary category, a
/// room (region) with a room type, and a floor index. World frame z up, metres.

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "travexplorer/core/types.hpp"

namespace travexplorer::sim {

/// Axis-aligned box in world coordinates (metres).
using Box3 = Eigen::AlignedBox3d;
/// Axis-aligned rectangle in the xy plane (metres).
using Rect2 = Eigen::AlignedBox2d;

/// A room or region (bedroom, corridor, ...) on one floor.
struct Room {
  int id = -1;
  std::string type;      ///< "bedroom", "bathroom", "kitchen", "living_room", "office", "corridor"
  int floor = 0;         ///< floor index, 0 = ground floor
  Rect2 bounds_xy;       ///< inner extent (between wall faces)
  double floor_z_m = 0;  ///< height of the walking surface
};

/// One labelled object: a chair, a wall segment, a floor patch, a stair.
struct Instance {
  int id = -1;
  std::string category;  ///< open vocabulary, e.g. "chair", "stairs", "floor"
  int room_id = -1;      ///< -1 when the object belongs to no single room
  int floor = 0;         ///< floor index of the storey the object stands on
  Box3 bounds;           ///< bounding box of its triangles (empty until geometry is added)
};

/// Triangle mesh with per-triangle instance ids, rooms and instances.
/// Triangles wind counter-clockwise seen from outside (normal = (b-a) x (c-a)).
class Scene {
 public:
  /// Adds a room and returns its id (ids are 0, 1, 2, ... in order).
  int add_room(const std::string& type, int floor, const Rect2& bounds_xy, double floor_z_m);
  /// Adds an instance without geometry and returns its id.
  int add_instance(const std::string& category, int room_id, int floor);
  /// Appends a triangle (world coordinates) labelled with `instance_id`.
  void add_triangle(int instance_id, const Vec3& a, const Vec3& b, const Vec3& c);
  /// Appends a closed box (12 outward-facing triangles) labelled with `instance_id`.
  void add_box(int instance_id, const Box3& box);

  [[nodiscard]] const std::vector<Vec3f>& vertices() const { return vertices_; }
  [[nodiscard]] const std::vector<std::array<uint32_t, 3>>& triangles() const { return triangles_; }
  /// Instance id of every triangle, parallel to triangles().
  [[nodiscard]] const std::vector<int32_t>& triangle_instances() const { return triangle_instance_; }
  [[nodiscard]] const std::vector<Instance>& instances() const { return instances_; }
  [[nodiscard]] const std::vector<Room>& rooms() const { return rooms_; }
  [[nodiscard]] const Instance& instance(int id) const;
  [[nodiscard]] const Room& room(int id) const;
  /// Ids of all instances of `category` (exact string match).
  [[nodiscard]] std::vector<int> instances_of(const std::string& category) const;
  /// Bounding box of all vertices.
  [[nodiscard]] Box3 bounds() const;
  /// Unit normal of triangle `triangle_index` from its winding.
  [[nodiscard]] Vec3 triangle_normal(uint32_t triangle_index) const;
  /// FNV-1a hash of vertices, triangles, labels, instances and rooms: equal
  /// scenes have equal hashes (used to prove the generator is deterministic).
  [[nodiscard]] uint64_t hash() const;

 private:
  std::vector<Vec3f> vertices_;
  std::vector<std::array<uint32_t, 3>> triangles_;
  std::vector<int32_t> triangle_instance_;
  std::vector<Instance> instances_;
  std::vector<Room> rooms_;
};

}  // namespace travexplorer::sim
