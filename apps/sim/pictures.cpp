#include "pictures.hpp"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <map>

#include "travexplorer/core/error.hpp"
#include "travexplorer/semantics/perception.hpp"
#include "common.hpp"

namespace fs = std::filesystem;

namespace travexplorer::simapp {
namespace {

// Colours (BGR).
const cv::Scalar kBackground(255, 255, 255);
const cv::Scalar kObstacle(80, 80, 80);
const cv::Scalar kInflated(190, 190, 245);  // candidate removed by inflation: light red
const cv::Scalar kFrontierActive(255, 0, 255);
const cv::Scalar kFrontierDormant(160, 120, 160);
const cv::Scalar kTarget(0, 0, 230);
const cv::Scalar kStairs(230, 90, 0);
const cv::Scalar kOtherInstance(0, 150, 255);
const cv::Scalar kTrajectory(20, 20, 20);
const cv::Scalar kTrajectoryOther(200, 200, 200);
const cv::Scalar kPath(230, 200, 0);
const cv::Scalar kStart(0, 170, 0);
const cv::Scalar kEnd(0, 0, 255);
const cv::Scalar kGoal(0, 215, 255);
const cv::Scalar kViewPoint(120, 200, 120);
const cv::Scalar kText(0, 0, 0);

constexpr int kPanelMaxPx = 720;

/// Height colour (viridis) of z over [z0, z1].
cv::Scalar height_colour(double z, double z0, double z1) {
  static const cv::Mat lut = [] {
    cv::Mat ramp(1, 256, CV_8UC1);
    for (int i = 0; i < 256; ++i) ramp.at<uint8_t>(0, i) = uint8_t(i);
    cv::Mat out;
    cv::applyColorMap(ramp, out, cv::COLORMAP_VIRIDIS);
    return out;
  }();
  const double t = z1 > z0 ? std::clamp((z - z0) / (z1 - z0), 0.0, 1.0) : 0.5;
  const cv::Vec3b& c = lut.at<cv::Vec3b>(0, int(std::lround(t * 255)));
  return {double(c[0]), double(c[1]), double(c[2])};
}

/// Value heat (jet) of s in [0, 1], blended with white by (1 - r).
cv::Scalar value_colour(double s, double r) {
  static const cv::Mat lut = [] {
    cv::Mat ramp(1, 256, CV_8UC1);
    for (int i = 0; i < 256; ++i) ramp.at<uint8_t>(0, i) = uint8_t(i);
    cv::Mat out;
    cv::applyColorMap(ramp, out, cv::COLORMAP_JET);
    return out;
  }();
  const cv::Vec3b& c = lut.at<cv::Vec3b>(0, int(std::lround(std::clamp(s, 0.0, 1.0) * 255)));
  const double a = 0.25 + 0.75 * std::clamp(r, 0.0, 1.0);
  return {255 * (1 - a) + c[0] * a, 255 * (1 - a) + c[1] * a, 255 * (1 - a) + c[2] * a};
}

/// Extent of the picture in metres and the pixel scale.
struct Frame2D {
  double x0 = 0, y0 = 0, z0 = 0;  // min corner (metres)
  double x1 = 1, y1 = 1, z1 = 1;  // max corner
  double res = 0.05;              // metres per cell
  int scale = 2;                  // pixels per cell
  VoxelIndex lo, hi;              // index box of the picture (cells are drawn from indices: no gaps)
  [[nodiscard]] int width() const { return (hi.x - lo.x + 1) * scale; }
  [[nodiscard]] int depth() const { return (hi.y - lo.y + 1) * scale; }
  [[nodiscard]] int height() const { return (hi.z - lo.z + 1) * scale; }
  /// Top-down pixel of (x, y): north (+y) up.
  [[nodiscard]] cv::Point top(double x, double y) const {
    return {int(std::floor((x - x0) / res * scale)), int(std::floor((y1 - y) / res * scale))};
  }
  /// Top-left pixel of voxel v's top-down cell.
  [[nodiscard]] cv::Point top_cell(const VoxelIndex& v) const { return {(v.x - lo.x) * scale, (hi.y - v.y) * scale}; }
  /// Top-left pixel of voxel v's side-elevation cell.
  [[nodiscard]] cv::Point side_cell(const VoxelIndex& v) const { return {(v.x - lo.x) * scale, (hi.z - v.z) * scale}; }
  /// Side-elevation pixel of (x, z): up is up.
  [[nodiscard]] cv::Point side(double x, double z) const {
    return {int(std::floor((x - x0) / res * scale)), int(std::floor((z1 - z) / res * scale))};
  }
};

void fill_cell(cv::Mat& img, cv::Point p, int scale, const cv::Scalar& c) {
  const cv::Rect r(p.x, p.y, scale, scale);
  const cv::Rect clipped = r & cv::Rect(0, 0, img.cols, img.rows);
  if (clipped.area() > 0) img(clipped).setTo(c);
}

void put_text(cv::Mat& img, const std::string& text, cv::Point at, double size = 0.45, int thickness = 1,
              const cv::Scalar& colour = kText) {
  cv::putText(img, text, at, cv::FONT_HERSHEY_SIMPLEX, size, colour, thickness, cv::LINE_AA);
}

void draw_star(cv::Mat& img, cv::Point c, int r, const cv::Scalar& fill) {
  std::vector<cv::Point> pts;
  for (int i = 0; i < 10; ++i) {
    const double a = -CV_PI / 2 + i * CV_PI / 5;
    const double rr = i % 2 == 0 ? r : r * 0.45;
    pts.emplace_back(c.x + int(std::lround(rr * std::cos(a))), c.y + int(std::lround(rr * std::sin(a))));
  }
  cv::fillPoly(img, std::vector<std::vector<cv::Point>>{pts}, fill, cv::LINE_AA);
  cv::polylines(img, std::vector<std::vector<cv::Point>>{pts}, true, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
}

int floor_of(double z, double f2f) { return int(std::lround(z / f2f)); }

/// Everything the panels draw, gathered once from the explorer.
struct Scene2D {
  Frame2D f;
  double f2f = 3.0;
  std::vector<std::pair<VoxelIndex, uint8_t>> flagged;  // traversability flags (sorted by z)
  std::vector<VoxelIndex> occupied;                     // sorted by z
  std::vector<int> floors;                              // storeys present
  int target_query = -1;
};

Scene2D gather(const Explorer& ex, const PictureContext& ctx) {
  Scene2D s;
  s.f2f = ctx.floor_to_floor_m;
  const GridGeometry& g = ex.map().geometry();
  s.f.res = g.resolution_m();
  IndexBox box;
  ex.map().for_each_occupied([&](const VoxelIndex& v) {
    s.occupied.push_back(v);
    box.extend(v);
  });
  ex.traversability().for_each_flagged([&](const VoxelIndex& v, uint8_t b) {
    if (b & (TraversabilityLayer::kCandidate | TraversabilityLayer::kTraversable)) {
      s.flagged.emplace_back(v, b);
      box.extend(v);
    }
  });
  auto by_z = [](const VoxelIndex& a, const VoxelIndex& b) { return a.z < b.z; };
  std::stable_sort(s.occupied.begin(), s.occupied.end(), by_z);
  std::stable_sort(s.flagged.begin(), s.flagged.end(),
                   [&](const auto& a, const auto& b) { return by_z(a.first, b.first); });

  std::vector<Vec3> pts;
  for (const TrajectoryPoint& p : ex.trajectory()) pts.push_back(p.position);
  for (const Vec3& p : ctx.true_trajectory) pts.push_back(p);
  pts.push_back(ctx.start_world);
  if (ctx.goals)
    for (const sim::ObjectGoal& goal : *ctx.goals) pts.push_back(goal.position);
  for (const Vec3& p : pts) box.extend(g.index_of(p));
  if (box.empty()) box.extend(VoxelIndex{0, 0, 0});
  box = box.expanded(6, 6, 4);
  s.f.lo = box.min;
  s.f.hi = box.max;
  s.f.x0 = box.min.x * s.f.res;
  s.f.y0 = box.min.y * s.f.res;
  s.f.z0 = box.min.z * s.f.res;
  s.f.x1 = (box.max.x + 1) * s.f.res;
  s.f.y1 = (box.max.y + 1) * s.f.res;
  s.f.z1 = (box.max.z + 1) * s.f.res;
  const int nx = box.max.x - box.min.x + 1;
  s.f.scale = std::clamp(kPanelMaxPx / std::max(1, nx), 1, 4);

  std::map<int, bool> floors;
  for (const auto& [v, b] : s.flagged)
    if (b & TraversabilityLayer::kTraversable) floors[floor_of(g.center_of(v).z(), s.f2f)] = true;
  for (const Vec3& p : ctx.true_trajectory) floors[floor_of(p.z(), s.f2f)] = true;
  floors[floor_of(ctx.start_world.z(), s.f2f)] = true;
  for (const auto& [k, _] : floors) s.floors.push_back(k);
  s.target_query = ex.instances().query_index(normalize_label(ex.target()));
  return s;
}

double trav_z_min(const Scene2D& s, const GridGeometry& g) {
  return s.flagged.empty() ? s.f.z0 : g.center_of(s.flagged.front().first).z();
}
double trav_z_max(const Scene2D& s, const GridGeometry& g) {
  return s.flagged.empty() ? s.f.z1 : g.center_of(s.flagged.back().first).z();
}

void draw_trajectory_top(cv::Mat& img, const Explorer& ex, const PictureContext& ctx, const Scene2D& s, int floor) {
  const auto traj = ex.trajectory();
  for (size_t i = 1; i < traj.size(); ++i) {
    const Vec3& a = traj[i - 1].position;
    const Vec3& b = traj[i].position;
    const bool here = floor_of(a.z(), s.f2f) == floor || floor_of(b.z(), s.f2f) == floor;
    cv::line(img, s.f.top(a.x(), a.y()), s.f.top(b.x(), b.y()), here ? kTrajectory : kTrajectoryOther, here ? 2 : 1,
             cv::LINE_AA);
  }
  (void)ctx;
}

void draw_markers_top(cv::Mat& img, const Explorer& ex, const PictureContext& ctx, const Scene2D& s, int floor) {
  const int r = std::max(4, 3 * s.f.scale);
  if (ctx.goals) {
    for (const sim::ObjectGoal& goal : *ctx.goals) {
      if (goal.floor != floor) continue;
      for (const sim::ViewPoint& vp : goal.view_points)
        cv::circle(img, s.f.top(vp.position.x(), vp.position.y()), 1, kViewPoint, cv::FILLED);
      draw_star(img, s.f.top(goal.position.x(), goal.position.y()), r + 3, kGoal);
    }
  }
  const auto path = ex.path_world();
  for (size_t i = 1; i < path.size(); ++i)
    cv::line(img, s.f.top(path[i - 1].x(), path[i - 1].y()), s.f.top(path[i].x(), path[i].y()), kPath, 2, cv::LINE_AA);
  if (const auto goal = ex.goal_world(); goal && floor_of(goal->z(), s.f2f) == floor) {
    const cv::Point c = s.f.top(goal->x(), goal->y());
    cv::drawMarker(img, c, kPath, cv::MARKER_TILTED_CROSS, r * 3, 2, cv::LINE_AA);
  }
  if (floor_of(ctx.start_world.z(), s.f2f) == floor)
    cv::circle(img, s.f.top(ctx.start_world.x(), ctx.start_world.y()), r, kStart, cv::FILLED, cv::LINE_AA);
  if (!ctx.true_trajectory.empty()) {
    const Vec3& e = ctx.true_trajectory.back();
    if (floor_of(e.z(), s.f2f) == floor) {
      const cv::Point c = s.f.top(e.x(), e.y());
      cv::drawMarker(img, c, kEnd, cv::MARKER_SQUARE, r * 2, 2, cv::LINE_AA);
      const auto traj = ex.trajectory();
      if (!traj.empty()) {
        const double yaw = traj.back().yaw_rad;
        const cv::Point tip(c.x + int(std::lround(2.5 * r * std::cos(yaw))),
                            c.y - int(std::lround(2.5 * r * std::sin(yaw))));
        cv::arrowedLine(img, c, tip, kEnd, 2, cv::LINE_AA, 0, 0.4);
      }
    }
  }
}

/// Top-down map of one storey.
cv::Mat floor_map(const Explorer& ex, const PictureContext& ctx, const Scene2D& s, int floor) {
  const GridGeometry& g = ex.map().geometry();
  cv::Mat img(s.f.depth(), s.f.width(), CV_8UC3, kBackground);
  const double zf = floor * s.f2f;
  const double zlo = trav_z_min(s, g), zhi = trav_z_max(s, g);
  // Obstacles between the knees and the head of a robot on this storey.
  for (const VoxelIndex& v : s.occupied) {
    const Vec3 c = g.center_of(v);
    if (c.z() < zf + 0.15 || c.z() > zf + 2.0) continue;
    fill_cell(img, s.f.top_cell(v), s.f.scale, kObstacle);
  }
  // Support voxels of this storey: inflated candidates, then traversable by height.
  for (const auto& [v, b] : s.flagged) {
    const Vec3 c = g.center_of(v);
    if (floor_of(c.z(), s.f2f) != floor) continue;
    const cv::Point p = s.f.top_cell(v);
    if (b & TraversabilityLayer::kTraversable)
      fill_cell(img, p, s.f.scale, height_colour(c.z(), zlo, zhi));
    else
      fill_cell(img, p, s.f.scale, kInflated);
  }
  // Frontiers.
  for (const FrontierCluster& fc : ex.frontiers().clusters()) {
    if (floor_of(fc.representative_world.z(), s.f2f) != floor) continue;
    for (const VoxelIndex& v : fc.cells)
      fill_cell(img, s.f.top_cell(v), s.f.scale, fc.dormant ? kFrontierDormant : kFrontierActive);
  }
  // Instances: target clusters red (filled when reliable), stairs blue, others orange.
  const InstanceMap& im = ex.instances();
  for (const SemanticCluster& sc : im.clusters()) {
    if (floor_of(sc.centroid_world.z() - 0.3, s.f2f) != floor) continue;
    const bool target = sc.query == s.target_query;
    const bool landmark = im.is_landmark(sc.query);
    const cv::Scalar colour = target ? kTarget : landmark ? kStairs : kOtherInstance;
    for (const Vec3f& p : sc.points_world) cv::circle(img, s.f.top(p.x(), p.y()), 1, colour, cv::FILLED);
    if (target) {
      const cv::Point c = s.f.top(sc.centroid_world.x(), sc.centroid_world.y());
      const bool reliable = im.is_reliable(sc);
      cv::circle(img, c, std::max(6, 4 * s.f.scale), kTarget, reliable ? cv::FILLED : 2, cv::LINE_AA);
      char buf[48];
      std::snprintf(buf, sizeof buf, "%.2f", sc.gamma);
      put_text(img, buf, c + cv::Point(8, -6), 0.4, 1, kTarget);
    }
  }
  draw_trajectory_top(img, ex, ctx, s, floor);
  draw_markers_top(img, ex, ctx, s, floor);
  return img;
}

/// Value-map heat of one storey.
cv::Mat floor_value(const Explorer& ex, const PictureContext& ctx, const Scene2D& s, int floor) {
  const GridGeometry& g = ex.value_map().geometry();
  cv::Mat img(s.f.depth(), s.f.width(), CV_8UC3, kBackground);
  const double zf = floor * s.f2f;
  for (const VoxelIndex& v : s.occupied) {
    const Vec3 c = ex.map().geometry().center_of(v);
    if (c.z() < zf + 0.15 || c.z() > zf + 2.0) continue;
    fill_cell(img, s.f.top_cell(v), s.f.scale, cv::Scalar(170, 170, 170));
  }
  ex.value_map().cells().for_each([&](const VoxelIndex& v, const ValueCell& cell) {
    if (cell.r <= 0.0f) return;
    const Vec3 c = g.center_of(v);
    if (floor_of(c.z(), s.f2f) != floor) return;
    fill_cell(img, s.f.top_cell(ex.map().geometry().index_of(c)), s.f.scale, value_colour(cell.s, cell.r));
  });
  draw_trajectory_top(img, ex, ctx, s, floor);
  if (ctx.goals)
    for (const sim::ObjectGoal& goal : *ctx.goals)
      if (goal.floor == floor) draw_star(img, s.f.top(goal.position.x(), goal.position.y()), 8, kGoal);
  return img;
}

/// Side elevation (x-z) of everything.
cv::Mat side_view(const Explorer& ex, const PictureContext& ctx, const Scene2D& s) {
  const GridGeometry& g = ex.map().geometry();
  cv::Mat img(s.f.height(), s.f.width(), CV_8UC3, kBackground);
  for (const VoxelIndex& v : s.occupied) fill_cell(img, s.f.side_cell(v), s.f.scale, cv::Scalar(185, 185, 185));
  const double zlo = trav_z_min(s, g), zhi = trav_z_max(s, g);
  for (const auto& [v, b] : s.flagged) {
    const Vec3 c = g.center_of(v);
    fill_cell(img, s.f.side_cell(v), s.f.scale,
              (b & TraversabilityLayer::kTraversable) ? height_colour(c.z(), zlo, zhi) : kInflated);
  }
  for (const FrontierCluster& fc : ex.frontiers().clusters())
    for (const VoxelIndex& v : fc.cells)
      fill_cell(img, s.f.side_cell(v), s.f.scale, fc.dormant ? kFrontierDormant : kFrontierActive);
  const auto traj = ex.trajectory();
  for (size_t i = 1; i < traj.size(); ++i)
    cv::line(img, s.f.side(traj[i - 1].position.x(), traj[i - 1].position.z() + 0.05),
             s.f.side(traj[i].position.x(), traj[i].position.z() + 0.05), kTrajectory, 2, cv::LINE_AA);
  if (ctx.goals)
    for (const sim::ObjectGoal& goal : *ctx.goals)
      draw_star(img, s.f.side(goal.position.x(), goal.position.z()), 8, kGoal);
  cv::circle(img, s.f.side(ctx.start_world.x(), ctx.start_world.z() + 0.05), 5, kStart, cv::FILLED, cv::LINE_AA);
  if (!ctx.true_trajectory.empty()) {
    const Vec3& e = ctx.true_trajectory.back();
    cv::drawMarker(img, s.f.side(e.x(), e.z() + 0.05), kEnd, cv::MARKER_SQUARE, 10, 2, cv::LINE_AA);
  }
  for (int floor : s.floors) {
    const cv::Point p = s.f.side(s.f.x0, floor * s.f2f);
    put_text(img, "floor " + std::to_string(floor), p + cv::Point(4, -4), 0.4);
  }
  return img;
}

cv::Mat labelled(const cv::Mat& panel, const std::string& label) {
  cv::Mat out(panel.rows + 22, panel.cols, CV_8UC3, kBackground);
  panel.copyTo(out(cv::Rect(0, 22, panel.cols, panel.rows)));
  put_text(out, label, {4, 16}, 0.5);
  cv::rectangle(out, cv::Rect(0, 22, panel.cols, panel.rows), cv::Scalar(0, 0, 0), 1);
  return out;
}

cv::Mat legend(int width) {
  cv::Mat out(28, std::max(width, 10), CV_8UC3, kBackground);
  struct Item {
    cv::Scalar colour;
    const char* text;
  };
  const Item items[] = {{kObstacle, "occupied"},
                        {height_colour(0.5, 0, 1), "traversable (by height)"},
                        {kInflated, "inflated"},
                        {kFrontierActive, "frontier"},
                        {kFrontierDormant, "dormant"},
                        {kTarget, "target (filled: reliable)"},
                        {kStairs, "stairs"},
                        {kGoal, "true goal"},
                        {kPath, "path / goal"},
                        {kStart, "start"},
                        {kEnd, "end"}};
  int x = 4;
  for (const Item& it : items) {
    cv::rectangle(out, cv::Rect(x, 8, 12, 12), it.colour, cv::FILLED);
    x += 16;
    put_text(out, it.text, {x, 19}, 0.4);
    int base = 0;
    x += cv::getTextSize(it.text, cv::FONT_HERSHEY_SIMPLEX, 0.4, 1, &base).width + 12;
  }
  return out;
}

cv::Mat stack_vertical(const std::vector<cv::Mat>& parts) {
  int w = 0, h = 0;
  for (const cv::Mat& m : parts) {
    w = std::max(w, m.cols);
    h += m.rows;
  }
  cv::Mat out(h, w, CV_8UC3, kBackground);
  int y = 0;
  for (const cv::Mat& m : parts) {
    m.copyTo(out(cv::Rect(0, y, m.cols, m.rows)));
    y += m.rows;
  }
  return out;
}

cv::Mat side_by_side(const cv::Mat& a, const cv::Mat& b, int gap = 8) {
  cv::Mat out(std::max(a.rows, b.rows), a.cols + gap + b.cols, CV_8UC3, kBackground);
  a.copyTo(out(cv::Rect(0, 0, a.cols, a.rows)));
  b.copyTo(out(cv::Rect(a.cols + gap, 0, b.cols, b.rows)));
  return out;
}

}  // namespace

cv::Mat render_episode_picture(const Explorer& explorer, const PictureContext& context) {
  const Scene2D s = gather(explorer, context);
  std::vector<cv::Mat> rows;
  for (int floor : s.floors) {
    const cv::Mat map = labelled(floor_map(explorer, context, s, floor), "floor " + std::to_string(floor) + ": map");
    const cv::Mat value =
        labelled(floor_value(explorer, context, s, floor), "floor " + std::to_string(floor) + ": value map");
    rows.push_back(side_by_side(map, value));
  }
  rows.push_back(labelled(side_view(explorer, context, s), "side elevation (x-z)"));
  cv::Mat body = stack_vertical(rows);
  cv::Mat header(48, body.cols, CV_8UC3, kBackground);
  put_text(header, context.title, {6, 18}, 0.55, 1);
  put_text(header, context.subtitle, {6, 40}, 0.5, 1);
  return stack_vertical({header, body, legend(body.cols)});
}

cv::Mat render_floor_panel(const Explorer& explorer, const PictureContext& context, double z_m) {
  const Scene2D s = gather(explorer, context);
  return floor_map(explorer, context, s, floor_of(z_m, s.f2f));
}

void write_png(const fs::path& path, const cv::Mat& image) {
  std::vector<uint8_t> bytes;
  if (!cv::imencode(".png", image, bytes)) throw InputError(path.string() + ": cannot encode the PNG");
  write_file_atomic(path, std::string(bytes.begin(), bytes.end()));
}

VideoRecorder::VideoRecorder(fs::path path, double fps) : path_(std::move(path)), fps_(fps) {}

VideoRecorder::~VideoRecorder() {
  try {
    close();
  } catch (...) {}
}

fs::path VideoRecorder::temp_path() const {
  std::string name = path_.filename().string();
  name.insert(0, 1, '.');
  name += ".tmp.mp4";
  return path_.parent_path() / name;
}

void VideoRecorder::add(const cv::Mat& frame_bgr) {
  cv::Mat frame = frame_bgr;
  if (!open_) {
    size_ = cv::Size(frame.cols & ~1, frame.rows & ~1);  // even sizes for the codecs
    open_ = true;
    const fs::path tmp = temp_path();
    use_png_ = !writer_.open(tmp.string(), cv::VideoWriter::fourcc('m', 'p', '4', 'v'), fps_, size_, true) ||
               !writer_.isOpened();
    if (use_png_) {
      frames_dir_ = path_.parent_path() / path_.stem();
      std::error_code ec;
      fs::create_directories(frames_dir_, ec);
    }
  }
  if (frame.size() != size_) cv::resize(frame_bgr, frame, size_);
  if (use_png_) {
    char name[32];
    std::snprintf(name, sizeof name, "frame_%05d.png", frames_);
    write_png(frames_dir_ / name, frame);
  } else {
    writer_.write(frame);
  }
  ++frames_;
}

fs::path VideoRecorder::close() {
  if (!open_) return {};
  open_ = false;
  if (use_png_) return frames_dir_;
  writer_.release();
  const fs::path tmp = temp_path();
  std::error_code ec;
  fs::rename(tmp, path_, ec);
  if (ec) throw InputError(path_.string() + ": cannot write the video (" + ec.message() + ")");
  return path_;
}

cv::Mat compose_video_frame(const uint8_t* rgb, int width, int height, const cv::Mat& map_panel,
                            const std::string& status) {
  cv::Mat rgb_view(height, width, CV_8UC3, const_cast<uint8_t*>(rgb));
  cv::Mat bgr;
  cv::cvtColor(rgb_view, bgr, cv::COLOR_RGB2BGR);
  // The map is letterboxed into a fixed box so every frame has the same size.
  const cv::Size box(2 * height, height);
  cv::Mat out(height + 26, width + box.width, CV_8UC3, kBackground);
  bgr.copyTo(out(cv::Rect(0, 0, width, height)));
  if (!map_panel.empty()) {
    const double k = std::min(double(box.width) / map_panel.cols, double(box.height) / map_panel.rows);
    cv::Mat panel;
    cv::resize(
        map_panel, panel,
        cv::Size(std::clamp(int(map_panel.cols * k), 1, box.width), std::clamp(int(map_panel.rows * k), 1, box.height)),
        0, 0, cv::INTER_AREA);
    panel.copyTo(
        out(cv::Rect(width + (box.width - panel.cols) / 2, (box.height - panel.rows) / 2, panel.cols, panel.rows)));
  }
  put_text(out, status, {6, height + 19}, 0.55);
  return out;
}

}  // namespace travexplorer::simapp
