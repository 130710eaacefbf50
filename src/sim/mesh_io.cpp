#include "travexplorer/sim/mesh_io.hpp"

#include <assimp/Exporter.hpp>
#include <assimp/Importer.hpp>
#include <assimp/postprocess.h>
#include <assimp/scene.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

namespace travexplorer::sim {

Validation MeshImportConfig::validate() const {
  if (!(floor_to_floor_m > 0))
    return ConfigIssue{"MeshImportConfig.floor_to_floor_m",
                       "must be > 0 (got " + std::to_string(floor_to_floor_m) + ")"};
  return std::nullopt;
}

namespace {

std::string extension(const std::string& path) {
  std::string e = std::filesystem::path(path).extension().string();
  for (char& c : e) c = char(std::tolower(static_cast<unsigned char>(c)));
  return e;
}

/// "<dir>/<stem>.semantic.txt" for "<dir>/<stem>.ply" or "<dir>/<stem>.semantic.glb".
std::string semantic_table_path(const std::string& path) {
  std::filesystem::path p(path);
  std::string stem = p.stem().string();
  const std::string suffix = ".semantic";
  if (stem.size() > suffix.size() && stem.compare(stem.size() - suffix.size(), suffix.size(), suffix) == 0)
    stem.resize(stem.size() - suffix.size());
  return (p.parent_path() / (stem + ".semantic.txt")).string();
}

uint32_t instance_colour(int id) { return uint32_t(id + 1) * 2654435761u & 0xffffffu; }

/// Builds an assimp scene with one mesh per instance (names "<cat>__<id>"),
/// optionally with vertex colours from instance_colour().
aiScene* make_ai_scene(const Scene& scene, bool colours, bool single_mesh, bool y_up) {
  auto* ai = new aiScene();
  ai->mRootNode = new aiNode("root");
  ai->mNumMaterials = 1;
  ai->mMaterials = new aiMaterial*[1];
  ai->mMaterials[0] = new aiMaterial();
  const aiString mat_name("default");
  ai->mMaterials[0]->AddProperty(&mat_name, AI_MATKEY_NAME);
  std::vector<std::vector<uint32_t>> tris_of(single_mesh ? 1 : scene.instances().size());
  for (uint32_t t = 0; t < scene.triangles().size(); ++t)
    tris_of[single_mesh ? 0 : size_t(scene.triangle_instances()[t])].push_back(t);
  std::vector<int> used;
  for (size_t i = 0; i < tris_of.size(); ++i)
    if (!tris_of[i].empty()) used.push_back(int(i));
  ai->mNumMeshes = unsigned(used.size());
  ai->mMeshes = new aiMesh*[used.size()];
  ai->mRootNode->mNumChildren = unsigned(used.size());
  ai->mRootNode->mChildren = new aiNode*[used.size()];
  for (size_t m = 0; m < used.size(); ++m) {
    const auto& tris = tris_of[used[m]];
    auto* mesh = new aiMesh();
    mesh->mPrimitiveTypes = aiPrimitiveType_TRIANGLE;
    mesh->mMaterialIndex = 0;
    mesh->mNumVertices = unsigned(3 * tris.size());
    mesh->mVertices = new aiVector3D[mesh->mNumVertices];
    if (colours) mesh->mColors[0] = new aiColor4D[mesh->mNumVertices];
    mesh->mNumFaces = unsigned(tris.size());
    mesh->mFaces = new aiFace[tris.size()];
    for (size_t f = 0; f < tris.size(); ++f) {
      const auto& tri = scene.triangles()[tris[f]];
      aiFace& face = mesh->mFaces[f];
      face.mNumIndices = 3;
      face.mIndices = new unsigned[3];
      const uint32_t c = instance_colour(scene.triangle_instances()[tris[f]]);
      for (int k = 0; k < 3; ++k) {
        const Vec3f& v = scene.vertices()[tri[k]];
        const unsigned vi = unsigned(3 * f + k);
        mesh->mVertices[vi] = y_up ? aiVector3D(v.x(), v.z(), -v.y()) : aiVector3D(v.x(), v.y(), v.z());
        if (colours)
          mesh->mColors[0][vi] = aiColor4D(float((c >> 16) & 0xff) / 255.0f, float((c >> 8) & 0xff) / 255.0f,
                                           float(c & 0xff) / 255.0f, 1.0f);
        face.mIndices[k] = vi;
      }
    }
    const std::string name =
        single_mesh ? std::string("scene") : scene.instance(used[m]).category + "__" + std::to_string(used[m]);
    mesh->mName = aiString(name);
    ai->mMeshes[m] = mesh;
    auto* node = new aiNode(name);
    node->mParent = ai->mRootNode;
    node->mNumMeshes = 1;
    node->mMeshes = new unsigned[1]{unsigned(m)};
    ai->mRootNode->mChildren[m] = node;
  }
  return ai;
}

void write_ai(const aiScene* ai, const std::string& format, const std::string& path) {
  Assimp::Exporter exporter;
  if (exporter.Export(ai, format, path) != AI_SUCCESS)
    throw InputError(path, 0, "", std::string("assimp export failed: ") + exporter.GetErrorString());
}

void write_semantic_table(const Scene& scene, const std::string& path) {
  std::ofstream out(path);
  if (!out) throw InputError(path, 0, "", "cannot open for writing");
  out << "HM3D Semantic Annotations\n";
  for (const Instance& inst : scene.instances()) {
    char hex[8];
    std::snprintf(hex, sizeof(hex), "%06X", instance_colour(inst.id));
    out << inst.id << "," << hex << ",\"" << inst.category << "\"," << inst.room_id << "\n";
  }
  if (!out) throw InputError(path, 0, "", "write failed");
}

struct TableEntry {
  int id;
  std::string category;
  int region;
};

std::map<uint32_t, TableEntry> read_semantic_table(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw InputError(path, 0, "", "cannot open semantic table");
  std::string line;
  if (!std::getline(in, line) || line.rfind("HM3D Semantic Annotations", 0) != 0)
    throw InputError(path, 1, "header", "first line must be 'HM3D Semantic Annotations'");
  std::map<uint32_t, TableEntry> table;
  int line_no = 1;
  while (std::getline(in, line)) {
    ++line_no;
    if (line.empty() || line == "\r") continue;
    const size_t c1 = line.find(','), c2 = line.find(',', c1 + 1);
    const size_t q1 = line.find('"', c2 + 1), q2 = line.find('"', q1 + 1);
    const size_t c3 = line.find(',', q2 + 1);
    if (c1 == std::string::npos || c2 == std::string::npos || q1 == std::string::npos || q2 == std::string::npos ||
        c3 == std::string::npos)
      throw InputError(path, line_no, "", "expected instanceID,HEXRGB,\"category\",regionID");
    try {
      TableEntry e{std::stoi(line.substr(0, c1)), line.substr(q1 + 1, q2 - q1 - 1), std::stoi(line.substr(c3 + 1))};
      table[uint32_t(std::stoul(line.substr(c1 + 1, c2 - c1 - 1), nullptr, 16))] = e;
    } catch (const std::exception&) {
      throw InputError(path, line_no, "", "bad number in instanceID,HEXRGB,\"category\",regionID");
    }
  }
  return table;
}

/// assimp 5.2's PLY reader loops forever on a header without "end_header"
/// (found by tests/fuzz/fuzz_scene): check the header before handing it over.
void check_ply_header(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::string line;
  if (!std::getline(in, line) || line.rfind("ply", 0) != 0)
    throw InputError(path, 1, "header", "expected the magic line 'ply'");
  for (int line_no = 2; line_no <= 10000 && std::getline(in, line); ++line_no) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line == "end_header") return;
  }
  throw InputError(path, 0, "header", "expected a PLY header ending in 'end_header'");
}

const aiScene* read_ai(Assimp::Importer& importer, const std::string& path) {
  if (!std::filesystem::exists(path)) throw InputError(path, 0, "", "file not found");
  if (extension(path) == ".ply") check_ply_header(path);
  const aiScene* ai = importer.ReadFile(path, aiProcess_Triangulate | aiProcess_SortByPType);
  if (!ai || !ai->mRootNode)
    throw InputError(path, 0, "", std::string("assimp cannot read it: ") + importer.GetErrorString());
  return ai;
}

Vec3 convert(const aiVector3D& v, bool y_up) { return y_up ? Vec3(v.x, -v.z, v.y) : Vec3(v.x, v.y, v.z); }

/// Visits every mesh instance with its accumulated transform and node name.
template <typename F>
void for_each_mesh(const aiScene* ai, const aiNode* node, const aiMatrix4x4& parent, F&& f) {
  const aiMatrix4x4 T = parent * node->mTransformation;
  for (unsigned m = 0; m < node->mNumMeshes; ++m) f(ai->mMeshes[node->mMeshes[m]], T, std::string(node->mName.C_Str()));
  for (unsigned c = 0; c < node->mNumChildren; ++c) for_each_mesh(ai, node->mChildren[c], T, f);
}

int floor_of(double z, double h) { return std::max(0, int(std::lround(z / h))); }

/// Colour-labelled import: every triangle's instance is its first vertex's colour.
Scene import_by_colour(const aiScene* ai, const std::string& path, const std::string& table_path,
                       const MeshImportConfig& cfg) {
  const auto table = read_semantic_table(table_path);
  Scene scene;
  std::map<int, int> region_to_room, id_to_instance;
  struct Tri {
    int key;
    Vec3 a, b, c;
  };
  std::vector<Tri> tris;
  for_each_mesh(ai, ai->mRootNode, aiMatrix4x4(), [&](const aiMesh* mesh, const aiMatrix4x4& T, const std::string&) {
    if (!mesh->mColors[0]) throw InputError(path, 0, "mesh " + std::string(mesh->mName.C_Str()), "no vertex colours");
    for (unsigned f = 0; f < mesh->mNumFaces; ++f) {
      const aiFace& face = mesh->mFaces[f];
      if (face.mNumIndices != 3) continue;
      const aiColor4D& col = mesh->mColors[0][face.mIndices[0]];
      const uint32_t rgb = (uint32_t(std::lround(col.r * 255)) << 16) | (uint32_t(std::lround(col.g * 255)) << 8) |
                           uint32_t(std::lround(col.b * 255));
      const auto it = table.find(rgb);
      if (it == table.end()) {
        char hex[8];
        std::snprintf(hex, sizeof(hex), "%06X", rgb);
        throw InputError(table_path, 0, std::string("colour ") + hex, "used by " + path + " but not in the table");
      }
      tris.push_back({it->second.id, convert(T * mesh->mVertices[face.mIndices[0]], cfg.gltf_is_y_up),
                      convert(T * mesh->mVertices[face.mIndices[1]], cfg.gltf_is_y_up),
                      convert(T * mesh->mVertices[face.mIndices[2]], cfg.gltf_is_y_up)});
    }
  });
  // Instances in table order; floors from their lowest vertex.
  std::map<int, double> z_min;
  for (const Tri& t : tris) {
    const double z = std::min({t.a.z(), t.b.z(), t.c.z()});
    auto [it, fresh] = z_min.emplace(t.key, z);
    if (!fresh) it->second = std::min(it->second, z);
  }
  std::vector<const TableEntry*> entries;
  entries.reserve(table.size());
  for (const auto& [rgb, e] : table) entries.push_back(&e);
  std::sort(entries.begin(), entries.end(), [](auto* a, auto* b) { return a->id < b->id; });
  for (const TableEntry* e : entries) {
    if (!z_min.count(e->id)) continue;
    const int floor = floor_of(z_min[e->id], cfg.floor_to_floor_m);
    int room = -1;
    if (e->region >= 0) {
      auto [it, fresh] = region_to_room.emplace(e->region, -1);
      if (fresh)
        it->second =
            scene.add_room("region_" + std::to_string(e->region), floor, Rect2(), floor * cfg.floor_to_floor_m);
      room = it->second;
    }
    id_to_instance[e->id] = scene.add_instance(e->category, room, floor);
  }
  for (const Tri& t : tris) scene.add_triangle(id_to_instance.at(t.key), t.a, t.b, t.c);
  return scene;
}

}  // namespace

void export_scene(const Scene& scene, const std::string& path) {
  const std::string ext = extension(path);
  if (ext == ".obj" || ext == ".glb") {
    std::unique_ptr<aiScene> ai(make_ai_scene(scene, false, false, ext == ".glb"));
    write_ai(ai.get(), ext == ".obj" ? "obj" : "glb2", path);
  } else if (ext == ".ply") {
    std::unique_ptr<aiScene> ai(make_ai_scene(scene, true, true, false));
    write_ai(ai.get(), "ply", path);
    write_semantic_table(scene, semantic_table_path(path));
  } else {
    throw InputError(path, 0, "", "unsupported extension '" + ext + "' (use .obj, .ply or .glb)");
  }
}

Scene import_scene(const std::string& path, const MeshImportConfig& config) {
  ensure_valid(config);
  const std::string ext = extension(path);
  Assimp::Importer importer;
  const aiScene* ai = read_ai(importer, path);
  if (ext == ".ply") {
    MeshImportConfig z_up = config;
    z_up.gltf_is_y_up = false;
    return import_by_colour(ai, path, semantic_table_path(path), z_up);
  }
  const bool y_up = (ext == ".glb" || ext == ".gltf") && config.gltf_is_y_up;
  if (ext != ".obj" && ext != ".glb" && ext != ".gltf")
    throw InputError(path, 0, "", "unsupported extension '" + ext + "' (use .obj, .ply, .glb or .gltf)");
  Scene scene;
  std::map<std::string, int> key_to_instance;
  struct Pending {
    std::string name;
    std::vector<Vec3> verts;
  };
  std::vector<Pending> pending;
  for_each_mesh(ai, ai->mRootNode, aiMatrix4x4(),
                [&](const aiMesh* mesh, const aiMatrix4x4& T, const std::string& node_name) {
                  // Node name first; OBJ groups may name only the mesh; then the material.
                  std::string name = node_name;
                  if (name.empty() || name == "root" || name == "defaultobject") name = mesh->mName.C_Str();
                  if (name.empty()) {
                    aiString mat;
                    if (ai->mMaterials[mesh->mMaterialIndex]->Get(AI_MATKEY_NAME, mat) == AI_SUCCESS)
                      name = mat.C_Str();
                  }
                  if (name.empty())
                    throw InputError(path, 0, "mesh " + std::to_string(pending.size()),
                                     "has no node, mesh or material name to label it");
                  Pending p{name, {}};
                  for (unsigned f = 0; f < mesh->mNumFaces; ++f) {
                    const aiFace& face = mesh->mFaces[f];
                    if (face.mNumIndices != 3) continue;
                    for (int k = 0; k < 3; ++k) p.verts.push_back(convert(T * mesh->mVertices[face.mIndices[k]], y_up));
                  }
                  pending.push_back(std::move(p));
                });
  for (const Pending& p : pending) {
    if (p.verts.empty()) continue;
    auto it = key_to_instance.find(p.name);
    if (it == key_to_instance.end()) {
      const size_t sep = p.name.rfind("__");
      const std::string category = sep == std::string::npos ? p.name : p.name.substr(0, sep);
      double z = p.verts[0].z();
      for (const Vec3& v : p.verts) z = std::min(z, v.z());
      it =
          key_to_instance.emplace(p.name, scene.add_instance(category, -1, floor_of(z, config.floor_to_floor_m))).first;
    }
    for (size_t k = 0; k + 2 < p.verts.size(); k += 3)
      scene.add_triangle(it->second, p.verts[k], p.verts[k + 1], p.verts[k + 2]);
  }
  return scene;
}

void export_hm3d_scene(const Scene& scene, const std::string& directory, const std::string& name) {
  const std::filesystem::path dir(directory);
  {
    std::unique_ptr<aiScene> ai(make_ai_scene(scene, false, true, true));
    write_ai(ai.get(), "glb2", (dir / (name + ".glb")).string());
  }
  {
    // One mesh per instance: glTF readers may merge coincident vertices of a
    // mesh, which must not mix the colours of touching instances.
    std::unique_ptr<aiScene> ai(make_ai_scene(scene, true, false, true));
    write_ai(ai.get(), "glb2", (dir / (name + ".semantic.glb")).string());
  }
  write_semantic_table(scene, (dir / (name + ".semantic.txt")).string());
}

Scene load_hm3d_scene(const std::string& glb_path, const MeshImportConfig& config) {
  ensure_valid(config);
  if (!std::filesystem::exists(glb_path)) throw InputError(glb_path, 0, "", "file not found");
  std::filesystem::path p(glb_path);
  const std::string semantic = (p.parent_path() / (p.stem().string() + ".semantic.glb")).string();
  Assimp::Importer importer;
  const aiScene* ai = read_ai(importer, semantic);
  return import_by_colour(ai, semantic, semantic_table_path(semantic), config);
}

}  // namespace travexplorer::sim
