#pragma once
/// Helpers for Config::validate() messages (internal: not part of the API).

#include <cmath>
#include <cstdio>
#include <string>
#include <string_view>

#include "travexplorer/core/error.hpp"

namespace travexplorer::internal {

/// A number as a validation message shows it ("%g": 0.25, 1e+30, nan).
inline std::string format_number(double v) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%g", v);
  return buf;
}

/// "<component>.<field>: must be > 0 (got v)" unless v is finite and > 0.
inline Validation require_positive(std::string_view component, std::string_view field, double v) {
  if (v > 0.0 && std::isfinite(v)) return std::nullopt;
  return ConfigIssue{std::string(component) + "." + std::string(field), "must be > 0 (got " + format_number(v) + ")"};
}

}  // namespace travexplorer::internal
