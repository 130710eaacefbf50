#pragma once
/// RViz markers of the explorer's state (visualization_msgs/MarkerArray in
/// the odometry frame, published by RunnerPort::publish_markers): occupancy, traversable voxels, inflated voxels,
/// frontiers (active / dormant), instances with confidence, value-map heat,
/// the tour, the path and the executed trajectory.

#include <string>

#include <vector>

#include "travexplorer/explorer/explorer.hpp"
#include "ros_port.hpp"

namespace travexplorer::go2 {

/// Marker namespaces (one Marker each, id 0, except instance labels).
inline constexpr const char* kMarkerNamespaces[] = {
    "occupancy", "traversable", "inflated", "frontiers_active", "frontiers_dormant", "instances", "instance_labels",
    "value_map", "tour",        "path",     "trajectory"};

/// Fills `out` from the explorer (call from the thread that steps it).
/// At most `max_points` points per voxel layer (a uniform subsample beyond).
void build_markers(const Explorer& explorer, std::vector<PortMarker>& out, size_t max_points = 150000);

}  // namespace travexplorer::go2
