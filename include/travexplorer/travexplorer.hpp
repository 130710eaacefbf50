#pragma once
/// Umbrella header: the public API of the travexplorer core library.

#include "travexplorer/core/camera.hpp"
#include "travexplorer/core/error.hpp"
#include "travexplorer/core/types.hpp"
#include "travexplorer/core/version.hpp"
#include "travexplorer/core/voxel_grid.hpp"
