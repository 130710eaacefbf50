#include "markers.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace travexplorer::go2 {
namespace {

using Marker = PortMarker;
using Colour = std::array<float, 4>;
using Point = std::array<double, 3>;

Colour rgba(float r, float g, float b, float a = 1.0f) { return {r, g, b, a}; }

Point point(const Vec3& p) { return {p.x(), p.y(), p.z()}; }

Marker make(const char* ns, int type, double scale, const Colour& colour) {
  Marker m;
  m.ns = ns;
  m.id = 0;
  m.type = type;
  m.action = kMarkerAdd;
  m.scale = {scale, scale, scale};
  m.rgba = colour;
  return m;
}

/// Keeps every k-th point so at most `max_points` remain.
void thin(std::vector<Point>& pts, std::vector<Colour>* colours, size_t max_points) {
  if (pts.size() <= max_points) return;
  const size_t k = (pts.size() + max_points - 1) / max_points;
  size_t w = 0;
  for (size_t i = 0; i < pts.size(); i += k, ++w) {
    pts[w] = pts[i];
    if (colours) (*colours)[w] = (*colours)[i];
  }
  pts.resize(w);
  if (colours) colours->resize(w);
}

Colour heat(float s) {
  s = std::clamp(s, 0.0f, 1.0f);
  return rgba(s, 0.2f + 0.6f * (1.0f - std::abs(2.0f * s - 1.0f)), 1.0f - s, 0.8f);
}

}  // namespace

void build_markers(const Explorer& explorer, std::vector<PortMarker>& out, size_t max_points) {
  out.clear();
  Marker clear;  // drops the previous labels (their number changes)
  clear.action = kMarkerDeleteAll;
  out.push_back(clear);
  const GridGeometry& g = explorer.map().geometry();
  const double res = g.resolution_m();

  Marker occ = make("occupancy", kMarkerCubeList, res, rgba(0.55f, 0.55f, 0.6f, 0.9f));
  explorer.map().for_each_occupied([&](const VoxelIndex& v) { occ.points.push_back(point(g.center_of(v))); });
  thin(occ.points, nullptr, max_points);

  Marker trav = make("traversable", kMarkerCubeList, res, rgba(0.1f, 0.8f, 0.2f, 0.7f));
  explorer.traversability().for_each_traversable(
      [&](const VoxelIndex& v) { trav.points.push_back(point(g.center_of(v))); });
  thin(trav.points, nullptr, max_points);

  Marker infl = make("inflated", kMarkerCubeList, res, rgba(0.9f, 0.5f, 0.1f, 0.4f));
  explorer.inflator().counts().for_each([&](const VoxelIndex& v, uint16_t c) {
    if (c != 0) infl.points.push_back(point(g.center_of(v)));
  });
  thin(infl.points, nullptr, max_points);

  Marker fa = make("frontiers_active", kMarkerCubeList, res, rgba(1.0f, 0.1f, 0.1f, 0.9f));
  Marker fd = make("frontiers_dormant", kMarkerCubeList, res, rgba(0.4f, 0.1f, 0.5f, 0.6f));
  for (const FrontierCluster& c : explorer.frontiers().clusters())
    for (const VoxelIndex& v : c.cells) (c.dormant ? fd : fa).points.push_back(point(g.center_of(v)));
  thin(fa.points, nullptr, max_points);
  thin(fd.points, nullptr, max_points);

  Marker inst = make("instances", kMarkerPoints, res, rgba(1, 1, 1));
  int label_id = 0;
  std::vector<Marker> labels;
  for (const SemanticCluster& c : explorer.instances().clusters()) {
    const float conf = float(std::clamp(c.gamma, 0.0, 1.0));
    const Colour colour = c.query == 0 ? rgba(1.0f, 0.85f * (1 - conf), 0.0f) : rgba(0.2f, 0.5f, 1.0f);
    for (const Vec3f& p : c.points_world) {
      inst.points.push_back(point(p.cast<double>()));
      inst.colors.push_back(colour);
    }
    Marker label;
    label.ns = "instance_labels";
    label.id = label_id++;
    label.type = kMarkerText;
    label.action = kMarkerAdd;
    label.position = point(c.centroid_world + Vec3(0, 0, 0.3));
    label.scale = {0.2, 0.2, 0.2};
    label.rgba = rgba(1, 1, 1);
    char buf[96];
    const std::string& q = (c.query >= 0 && size_t(c.query) < explorer.perception_queries().size())
                               ? explorer.perception_queries()[size_t(c.query)]
                               : std::string("?");
    std::snprintf(buf, sizeof buf, "%s %.2f (n %.1f)", q.c_str(), c.gamma, c.n);
    label.text = buf;
    labels.push_back(std::move(label));
  }
  thin(inst.points, &inst.colors, max_points);

  Marker value = make("value_map", kMarkerCubeList, res, rgba(1, 1, 1));
  explorer.value_map().cells().for_each([&](const VoxelIndex& v, const ValueCell& c) {
    if (c.r <= 0) return;
    value.points.push_back(point(g.center_of(v)));
    value.colors.push_back(heat(c.s));
  });
  thin(value.points, &value.colors, max_points);

  Marker tour = make("tour", kMarkerLineStrip, 0.05, rgba(1.0f, 1.0f, 0.0f));
  if (!explorer.trajectory().empty()) tour.points.push_back(point(explorer.trajectory().back().position));
  const auto pool = explorer.candidate_pool();
  for (size_t i : explorer.tour().order)
    if (i < pool.size()) tour.points.push_back(point(g.center_of(pool[i].goal)));

  Marker path = make("path", kMarkerLineStrip, 0.04, rgba(0.0f, 1.0f, 1.0f));
  for (const Vec3& p : explorer.path_world()) path.points.push_back(point(p));

  Marker traj = make("trajectory", kMarkerLineStrip, 0.03, rgba(1.0f, 0.3f, 1.0f));
  for (const TrajectoryPoint& p : explorer.trajectory()) traj.points.push_back(point(p.position));
  for (Marker* m : {&occ, &trav, &infl, &fa, &fd, &inst, &value, &tour, &path, &traj}) out.push_back(std::move(*m));
  for (Marker& m : labels) out.push_back(std::move(m));
  // A LINE_STRIP needs two points; RViz warns otherwise.
  for (Marker& m : out)
    if (m.type == kMarkerLineStrip && m.points.size() < 2) m.action = kMarkerDelete;
}

}  // namespace travexplorer::go2
