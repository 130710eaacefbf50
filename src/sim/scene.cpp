#include "travexplorer/sim/scene.hpp"

#include <cstring>

#include "travexplorer/core/error.hpp"

namespace travexplorer::sim {

int Scene::add_room(const std::string& type, int floor, const Rect2& bounds_xy, double floor_z_m) {
  Room r;
  r.id = int(rooms_.size());
  r.type = type;
  r.floor = floor;
  r.bounds_xy = bounds_xy;
  r.floor_z_m = floor_z_m;
  rooms_.push_back(r);
  return r.id;
}

int Scene::add_instance(const std::string& category, int room_id, int floor) {
  TRAVEXPLORER_ASSERT(room_id >= -1 && room_id < int(rooms_.size()), "unknown room id");
  Instance inst;
  inst.id = int(instances_.size());
  inst.category = category;
  inst.room_id = room_id;
  inst.floor = floor;
  instances_.push_back(inst);
  return inst.id;
}

void Scene::add_triangle(int instance_id, const Vec3& a, const Vec3& b, const Vec3& c) {
  TRAVEXPLORER_ASSERT(instance_id >= 0 && instance_id < int(instances_.size()), "unknown instance id");
  const auto base = uint32_t(vertices_.size());
  for (const Vec3* p : {&a, &b, &c}) {
    vertices_.push_back(p->cast<float>());
    instances_[instance_id].bounds.extend(*p);
  }
  triangles_.push_back({base, base + 1, base + 2});
  triangle_instance_.push_back(instance_id);
}

void Scene::add_box(int instance_id, const Box3& box) {
  TRAVEXPLORER_ASSERT(instance_id >= 0 && instance_id < int(instances_.size()), "unknown instance id");
  TRAVEXPLORER_ASSERT(!box.isEmpty(), "empty box");
  const Vec3& lo = box.min();
  const Vec3& hi = box.max();
  const auto base = uint32_t(vertices_.size());
  // Corner k has x = bit 0, y = bit 1, z = bit 2.
  for (int k = 0; k < 8; ++k)
    vertices_.push_back(
        Vec3f(float((k & 1) ? hi.x() : lo.x()), float((k & 2) ? hi.y() : lo.y()), float((k & 4) ? hi.z() : lo.z())));
  static constexpr uint32_t kFaces[12][3] = {
      {0, 2, 1}, {1, 2, 3},  // z- (bottom)
      {4, 5, 6}, {5, 7, 6},  // z+ (top)
      {0, 1, 4}, {1, 5, 4},  // y-
      {2, 6, 3}, {3, 6, 7},  // y+
      {0, 4, 2}, {2, 4, 6},  // x-
      {1, 3, 5}, {3, 7, 5},  // x+
  };
  for (const auto& f : kFaces) {
    triangles_.push_back({base + f[0], base + f[1], base + f[2]});
    triangle_instance_.push_back(instance_id);
  }
  instances_[instance_id].bounds.extend(box);
}

const Instance& Scene::instance(int id) const {
  TRAVEXPLORER_ASSERT(id >= 0 && id < int(instances_.size()), "instance id out of range");
  return instances_[id];
}

const Room& Scene::room(int id) const {
  TRAVEXPLORER_ASSERT(id >= 0 && id < int(rooms_.size()), "room id out of range");
  return rooms_[id];
}

std::vector<int> Scene::instances_of(const std::string& category) const {
  std::vector<int> ids;
  for (const Instance& inst : instances_)
    if (inst.category == category) ids.push_back(inst.id);
  return ids;
}

Box3 Scene::bounds() const {
  Box3 b;
  for (const Vec3f& v : vertices_) b.extend(v.cast<double>());
  return b;
}

Vec3 Scene::triangle_normal(uint32_t triangle_index) const {
  TRAVEXPLORER_ASSERT(triangle_index < triangles_.size(), "triangle index out of range");
  const auto& t = triangles_[triangle_index];
  const Vec3 a = vertices_[t[0]].cast<double>(), b = vertices_[t[1]].cast<double>(), c = vertices_[t[2]].cast<double>();
  const Vec3 n = (b - a).cross(c - a);
  const double len = n.norm();
  return len > 0 ? Vec3(n / len) : Vec3::UnitZ();
}

namespace {
struct Fnv {
  uint64_t h = 1469598103934665603ull;
  void bytes(const void* p, size_t n) {
    const auto* c = static_cast<const unsigned char*>(p);
    for (size_t i = 0; i < n; ++i) h = (h ^ c[i]) * 1099511628211ull;
  }
  template <typename T>
  void value(const T& v) {
    bytes(&v, sizeof(T));
  }
  void string(const std::string& s) {
    value(s.size());
    bytes(s.data(), s.size());
  }
};
}  // namespace

uint64_t Scene::hash() const {
  Fnv f;
  for (const Vec3f& v : vertices_) {
    f.value(v.x());
    f.value(v.y());
    f.value(v.z());
  }
  for (const auto& t : triangles_) f.bytes(t.data(), sizeof(uint32_t) * 3);
  f.bytes(triangle_instance_.data(), triangle_instance_.size() * sizeof(int32_t));
  for (const Instance& i : instances_) {
    f.string(i.category);
    f.value(i.room_id);
    f.value(i.floor);
  }
  for (const Room& r : rooms_) {
    f.string(r.type);
    f.value(r.floor);
    f.value(r.bounds_xy.min().x());
    f.value(r.bounds_xy.min().y());
    f.value(r.bounds_xy.max().x());
    f.value(r.bounds_xy.max().y());
  }
  return f.h;
}

}  // namespace travexplorer::sim
