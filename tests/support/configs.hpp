#pragma once
/// Component configs the tests pin explicitly, so a test about one of the
/// paper's properties does not change meaning when a default changes.

#include "travexplorer/map/traversability_layer.hpp"

namespace travexplorer::testing {

/// The paper's exclusive Eq. 1: in m = s the traversable set is M_s alone
/// (the default keeps M_g voxels not observed free as well).
inline TraversabilityConfig paper_rule() {
  TraversabilityConfig c;
  c.semantic_keeps_geometric = false;
  return c;
}

/// The traversability config with the union M_s ∪ (M_g \ observed free) in
/// m = s switched on or off, everything else at its default.
inline TraversabilityConfig with_union(bool semantic_keeps_geometric) {
  TraversabilityConfig c;
  c.semantic_keeps_geometric = semantic_keeps_geometric;
  return c;
}

}  // namespace travexplorer::testing
