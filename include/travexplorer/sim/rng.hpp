#pragma once
/// The simulator's random number generator is the shared core one.

#include "travexplorer/core/rng.hpp"

namespace travexplorer::sim {
using travexplorer::Rng;
}  // namespace travexplorer::sim
