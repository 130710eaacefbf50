#pragma once
/// Pictures of an episode from the Explorer's maps (OpenCV): per floor a
/// top-down view (occupancy, traversable voxels coloured by height, inflation,
/// active/dormant frontiers, instances, the trajectory and path, the goals)
/// and the value-map heat, plus a side elevation of the whole building; and
/// the video of the first-person RGB with the map beside it.

#include <opencv2/core.hpp>
#include <opencv2/videoio.hpp>

#include <filesystem>
#include <string>
#include <vector>

#include "travexplorer/explorer/explorer.hpp"
#include "travexplorer/sim/objectnav.hpp"

namespace travexplorer::simapp {

/// What the picture shows beyond the explorer's own state (ground truth).
struct PictureContext {
  std::string title;                                    ///< first text line (episode, scene, target)
  std::string subtitle;                                 ///< second line (method, outcome)
  const std::vector<sim::ObjectGoal>* goals = nullptr;  ///< ground-truth goal objects and view points
  Vec3 start_world = Vec3::Zero();
  Vec3 end_world = Vec3::Zero();      ///< ground-truth final feet position
  std::vector<Vec3> true_trajectory;  ///< ground-truth feet positions per step
  double floor_to_floor_m = 3.0;      ///< storey height: one top-down panel per storey
};

/// The episode picture: a header, per floor a top-down map and a value-map
/// heat panel, a side elevation (x-z) and a legend. BGR, 8 bit.
[[nodiscard]] cv::Mat render_episode_picture(const Explorer& explorer, const PictureContext& context);

/// The top-down map of the storey at height `z_m` (video frames).
[[nodiscard]] cv::Mat render_floor_panel(const Explorer& explorer, const PictureContext& context, double z_m);

/// Writes a PNG atomically. Throws InputError naming the file on failure.
void write_png(const std::filesystem::path& path, const cv::Mat& image);

/// Writes the first-person video: MP4 through cv::VideoWriter, or a PNG
/// sequence <stem>/frame_00000.png when no MP4 codec is available.
class VideoRecorder {
 public:
  /// `path` ends in .mp4; frames are written at `fps`.
  VideoRecorder(std::filesystem::path path, double fps);
  ~VideoRecorder();
  VideoRecorder(const VideoRecorder&) = delete;
  VideoRecorder& operator=(const VideoRecorder&) = delete;
  /// Appends one frame (BGR); the first frame fixes the size, later ones are resized to it.
  void add(const cv::Mat& frame_bgr);
  /// Finishes the file; returns what was written (the MP4 or the PNG folder).
  std::filesystem::path close();

 private:
  [[nodiscard]] std::filesystem::path temp_path() const;
  std::filesystem::path path_;
  std::filesystem::path frames_dir_;
  double fps_;
  cv::VideoWriter writer_;
  cv::Size size_;
  bool use_png_ = false;
  bool open_ = false;
  int frames_ = 0;
};

/// One video frame: the RGB image (R, G, B bytes) beside the map of the agent's
/// storey (letterboxed into a 2h x h box, so every frame has the same size) and a status line.
[[nodiscard]] cv::Mat compose_video_frame(const uint8_t* rgb, int width, int height, const cv::Mat& map_panel,
                                          const std::string& status);

}  // namespace travexplorer::simapp
