#pragma once
/// Scene import and export through assimp (OBJ, PLY, glTF/GLB) with two
/// labelling conventions:
///  - by name (OBJ, glTF/GLB): every node (or, without a node name, mesh) is
///    named "<category>__<instance key>" (e.g. "chair__12"); a name without
///    "__" is its own instance whose category is the whole name.
///  - by colour (PLY, and the HM3D layout): vertex colours 0xRRGGBB select an
///    instance from an HM3D semantic table "<stem>.semantic.txt": first line
///    "HM3D Semantic Annotations", then lines instanceID,HEXRGB,"category",regionID.
/// Floors are assigned from height (round(z_min / floor_to_floor_m)); rooms
/// are the table's region ids (colour convention) or -1 (name convention).

#include <string>

#include "travexplorer/core/error.hpp"
#include "travexplorer/sim/scene.hpp"

namespace travexplorer::sim {

/// Settings of import_scene / load_hm3d_scene.
struct MeshImportConfig {
  double floor_to_floor_m = 3.0;  ///< storey height used to assign floor indices
  /// glTF/GLB files are y-up by the glTF spec (HM3D's too) and are converted
  /// to z-up; OBJ and PLY are read as z-up. export_scene writes the same way.
  bool gltf_is_y_up = true;
  [[nodiscard]] Validation validate() const;
};

/// Writes `scene` as OBJ, PLY or GLB (by extension: .obj, .ply, .glb). OBJ and
/// GLB carry names "<category>__<id>"; PLY carries vertex colours and a
/// "<stem>.semantic.txt" table beside it. Throws InputError on failure.
void export_scene(const Scene& scene, const std::string& path);
/// Reads an OBJ / GLB / glTF (name convention) or PLY (colour convention, needs
/// "<stem>.semantic.txt"). Throws InputError naming the file and what is wrong.
[[nodiscard]] Scene import_scene(const std::string& path, const MeshImportConfig& config = MeshImportConfig());

/// Writes the HM3D layout into `directory`: <name>.glb (geometry),
/// <name>.semantic.glb (vertex colours per instance), <name>.semantic.txt.
void export_hm3d_scene(const Scene& scene, const std::string& directory, const std::string& name);
/// Reads the HM3D layout <stem>.semantic.glb + <stem>.semantic.txt (the plain
/// <stem>.glb is checked to exist; labels and geometry come from the semantic
/// mesh). Throws InputError naming the file and field.
[[nodiscard]] Scene load_hm3d_scene(const std::string& glb_path, const MeshImportConfig& config = MeshImportConfig());

}  // namespace travexplorer::sim
