#include "travexplorer/core/version.hpp"

namespace travexplorer {
const char* version() { return "0.1.0"; }
}  // namespace travexplorer
