#pragma once

namespace travexplorer {
/// Library version, "major.minor.patch".
const char* version();
}  // namespace travexplorer
