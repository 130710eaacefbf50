#pragma once
/// Loading pre-built maps for planning: an OctoMap .bt/.ot (load_octomap) or a
/// point cloud .ply (ASCII / binary_little_endian, vertex x y z as float or
/// double) or .pcd (DATA ascii / binary, fields x y z as F 4 or F 8) whose
/// points become occupied voxels (VoxelMap::mark_occupied). Every error is an
/// InputError naming the file and what was expected.

#include <filesystem>
#include <vector>

#include "travexplorer/core/types.hpp"
#include "travexplorer/map/voxel_map.hpp"

namespace travexplorer {

/// Points (metres) of a .ply or .pcd file; non-finite points are dropped.
/// Throws InputError "file: what was expected" on a missing, unreadable or
/// malformed file.
[[nodiscard]] std::vector<Vec3f> load_point_cloud(const std::filesystem::path& path);

/// A VoxelMap from `path` by extension: .bt/.ot via load_octomap (the file's
/// resolution), .ply/.pcd with `config` (each point's voxel occupied). Throws
/// InputError for another extension, a bad file or an empty cloud.
[[nodiscard]] VoxelMap load_map(const std::filesystem::path& path, const VoxelMapConfig& config = VoxelMapConfig{});

}  // namespace travexplorer
