#include "travexplorer/planning/map_loader.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>
#include <optional>
#include <sstream>
#include <string>

#include "travexplorer/map/octomap_io.hpp"

namespace travexplorer {
namespace {

std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return char(std::tolower(c)); });
  return s;
}

[[noreturn]] void fail(const std::filesystem::path& p, const std::string& what) {
  throw InputError(p.string() + ": " + what);
}

/// Coordinates beyond this (metres) are rejected: voxel indices must fit in int32.
constexpr double kMaxCoordinateM = 1.0e5;
/// Upper bound of a reserve() from a count in a file header (the file may lie).
constexpr size_t kMaxReserve = size_t(1) << 20;

/// A point from a file's double coordinates, or nullopt when one is not finite
/// or does not fit in a float.
std::optional<Vec3f> to_point(const double xyz[3]) {
  for (int a = 0; a < 3; ++a)
    if (!std::isfinite(xyz[a]) || std::abs(xyz[a]) > double(std::numeric_limits<float>::max())) return std::nullopt;
  return Vec3f(float(xyz[0]), float(xyz[1]), float(xyz[2]));
}

std::vector<std::string> split(const std::string& line) {
  std::istringstream in(line);
  std::vector<std::string> out;
  for (std::string t; in >> t;) out.push_back(t);
  return out;
}

/// Byte size of a PLY scalar type, 0 if unknown.
int ply_size(const std::string& t) {
  if (t == "char" || t == "uchar" || t == "int8" || t == "uint8") return 1;
  if (t == "short" || t == "ushort" || t == "int16" || t == "uint16") return 2;
  if (t == "int" || t == "uint" || t == "float" || t == "int32" || t == "uint32" || t == "float32") return 4;
  if (t == "double" || t == "float64") return 8;
  return 0;
}

std::vector<Vec3f> load_ply(const std::filesystem::path& path, std::ifstream& in) {
  std::string line;
  if (!std::getline(in, line) || line.rfind("ply", 0) != 0) fail(path, "expected the magic line 'ply'");
  std::string format;
  struct Prop {
    std::string name, type;
  };
  struct Element {
    std::string name;
    size_t count = 0;
    std::vector<Prop> props;
  };
  std::vector<Element> elements;
  int line_no = 1;
  while (true) {
    if (!std::getline(in, line)) fail(path, "header: expected 'end_header'");
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    const auto t = split(line);
    if (t.empty() || t[0] == "comment" || t[0] == "obj_info") continue;
    if (t[0] == "end_header") break;
    if (t[0] == "format") {
      if (t.size() < 2)
        fail(path, "line " + std::to_string(line_no) + ": format: expected ascii or binary_little_endian");
      format = t[1];
    } else if (t[0] == "element") {
      if (t.size() != 3) fail(path, "line " + std::to_string(line_no) + ": element: expected 'element NAME COUNT'");
      Element e;
      e.name = t[1];
      try {
        e.count = std::stoull(t[2]);
      } catch (...) {
        fail(path, "line " + std::to_string(line_no) + ": element " + t[1] + ": expected a count (got '" + t[2] + "')");
      }
      elements.push_back(e);
    } else if (t[0] == "property") {
      if (elements.empty()) fail(path, "line " + std::to_string(line_no) + ": property before any element");
      if (t.size() >= 2 && t[1] == "list") {
        if (elements.back().name == "vertex") fail(path, "vertex: list properties are not supported");
        elements.back().props.push_back({t.size() > 4 ? t[4] : "", "list " + (t.size() > 3 ? t[2] + " " + t[3] : "")});
      } else {
        if (t.size() != 3 || ply_size(t[1]) == 0)
          fail(path,
               "line " + std::to_string(line_no) + ": property: expected 'property TYPE NAME' with a scalar type");
        elements.back().props.push_back({t[2], t[1]});
      }
    }
  }
  if (format != "ascii" && format != "binary_little_endian")
    fail(path, "format: expected ascii or binary_little_endian (got '" + format + "')");
  const bool ascii = format == "ascii";
  std::vector<Vec3f> points;
  for (const Element& e : elements) {
    const bool vertex = e.name == "vertex";
    int ix = -1, iy = -1, iz = -1;
    bool has_list = false;
    for (size_t k = 0; k < e.props.size(); ++k) {
      if (e.props[k].name == "x") ix = int(k);
      if (e.props[k].name == "y") iy = int(k);
      if (e.props[k].name == "z") iz = int(k);
      has_list |= e.props[k].type.rfind("list", 0) == 0;
    }
    if (vertex) {
      if (ix < 0 || iy < 0 || iz < 0) fail(path, "vertex: expected properties x, y and z");
      for (int k : {ix, iy, iz})
        if (e.props[size_t(k)].type != "float" && e.props[size_t(k)].type != "double" &&
            e.props[size_t(k)].type != "float32" && e.props[size_t(k)].type != "float64")
          fail(path, "vertex: expected x, y, z of type float or double (got " + e.props[size_t(k)].type + ")");
      points.reserve(std::min(e.count, kMaxReserve));
    }
    if (!vertex && (has_list && !ascii)) {
      if (points.empty() && !elements.empty())
        fail(path, "element " + e.name + ": list properties before the vertices are not supported in binary files");
      break;  // everything needed has been read
    }
    for (size_t i = 0; i < e.count; ++i) {
      double xyz[3] = {0, 0, 0};
      if (ascii) {
        if (!std::getline(in, line))
          fail(path, "element " + e.name + ": expected " + std::to_string(e.count) + " rows, file ends at row " +
                         std::to_string(i));
        if (!vertex) continue;
        const auto t = split(line);
        if (t.size() < e.props.size())
          fail(path, "vertex " + std::to_string(i) + ": expected " + std::to_string(e.props.size()) + " values");
        try {
          xyz[0] = std::stod(t[size_t(ix)]);
          xyz[1] = std::stod(t[size_t(iy)]);
          xyz[2] = std::stod(t[size_t(iz)]);
        } catch (...) {
          fail(path, "vertex " + std::to_string(i) + ": expected numbers for x y z");
        }
      } else {
        for (size_t k = 0; k < e.props.size(); ++k) {
          const int sz = ply_size(e.props[k].type);
          char buf[8];
          if (!in.read(buf, sz))
            fail(path, "element " + e.name + ": truncated binary data at row " + std::to_string(i));
          if (!vertex) continue;
          const int axis = int(k) == ix ? 0 : int(k) == iy ? 1 : int(k) == iz ? 2 : -1;
          if (axis < 0) continue;
          if (sz == 4) {
            float f;
            std::memcpy(&f, buf, 4);
            xyz[axis] = f;
          } else {
            std::memcpy(&xyz[axis], buf, 8);
          }
        }
      }
      if (!vertex) continue;
      if (const auto p = to_point(xyz)) points.push_back(*p);
    }
    if (vertex) break;
  }
  if (std::none_of(elements.begin(), elements.end(), [](const Element& e) { return e.name == "vertex"; }))
    fail(path, "expected an element 'vertex'");
  return points;
}

std::vector<Vec3f> load_pcd(const std::filesystem::path& path, std::ifstream& in) {
  std::vector<std::string> fields, types;
  std::vector<int> sizes, counts;
  size_t points = 0;
  bool have_points = false;
  std::string data, line;
  int line_no = 0;
  while (data.empty()) {
    if (!std::getline(in, line)) fail(path, "header: expected a DATA line");
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    const auto t = split(line);
    if (t.empty() || t[0][0] == '#') continue;
    const std::string key = t[0];
    auto ints = [&](std::vector<int>& out) {
      out.clear();
      for (size_t i = 1; i < t.size(); ++i) {
        try {
          out.push_back(std::stoi(t[i]));
        } catch (...) {
          fail(path, "line " + std::to_string(line_no) + ": " + key + ": expected integers");
        }
      }
    };
    if (key == "FIELDS")
      fields.assign(t.begin() + 1, t.end());
    else if (key == "SIZE")
      ints(sizes);
    else if (key == "TYPE")
      types.assign(t.begin() + 1, t.end());
    else if (key == "COUNT")
      ints(counts);
    else if (key == "POINTS") {
      try {
        points = std::stoull(t.at(1));
        have_points = true;
      } catch (...) {
        fail(path, "line " + std::to_string(line_no) + ": POINTS: expected a count");
      }
    } else if (key == "DATA") {
      if (t.size() < 2) fail(path, "DATA: expected ascii or binary");
      data = t[1];
    } else if (key != "VERSION" && key != "WIDTH" && key != "HEIGHT" && key != "VIEWPOINT") {
      fail(path, "line " + std::to_string(line_no) + ": unknown header field '" + key + "'");
    }
  }
  if (data != "ascii" && data != "binary") fail(path, "DATA: expected ascii or binary (got '" + data + "')");
  if (!have_points) fail(path, "header: expected POINTS");
  if (counts.empty()) counts.assign(fields.size(), 1);
  if (sizes.size() != fields.size() || types.size() != fields.size() || counts.size() != fields.size())
    fail(path, "header: FIELDS, SIZE, TYPE and COUNT must have the same length");
  int ix = -1, iy = -1, iz = -1;
  for (size_t k = 0; k < fields.size(); ++k) {
    if (fields[k] == "x") ix = int(k);
    if (fields[k] == "y") iy = int(k);
    if (fields[k] == "z") iz = int(k);
  }
  if (ix < 0 || iy < 0 || iz < 0) fail(path, "FIELDS: expected x y z");
  for (int k : {ix, iy, iz})
    if (types[size_t(k)] != "F" || (sizes[size_t(k)] != 4 && sizes[size_t(k)] != 8) || counts[size_t(k)] != 1)
      fail(path, "field " + fields[size_t(k)] + ": expected TYPE F with SIZE 4 or 8 and COUNT 1");
  for (size_t k = 0; k < fields.size(); ++k) {
    if (sizes[k] != 1 && sizes[k] != 2 && sizes[k] != 4 && sizes[k] != 8)
      fail(path, "SIZE: field " + fields[k] + ": expected 1, 2, 4 or 8 (got " + std::to_string(sizes[k]) + ")");
    if (counts[k] < 1 || counts[k] > (1 << 16))
      fail(path, "COUNT: field " + fields[k] + ": expected 1..65536 (got " + std::to_string(counts[k]) + ")");
  }
  std::vector<Vec3f> out;
  out.reserve(std::min(points, kMaxReserve));
  if (data == "ascii") {
    size_t values = 0;
    for (int c : counts) values += size_t(c);
    std::vector<size_t> col(fields.size());
    for (size_t k = 0, c = 0; k < fields.size(); c += size_t(counts[k]), ++k) col[k] = c;
    for (size_t i = 0; i < points; ++i) {
      if (!std::getline(in, line))
        fail(path, "data: expected " + std::to_string(points) + " points, file ends at point " + std::to_string(i));
      const auto t = split(line);
      if (t.size() < values)
        fail(path, "point " + std::to_string(i) + ": expected " + std::to_string(values) + " values");
      try {
        const double xyz[3] = {std::stod(t[col[size_t(ix)]]), std::stod(t[col[size_t(iy)]]),
                               std::stod(t[col[size_t(iz)]])};
        if (const auto p = to_point(xyz)) out.push_back(*p);
      } catch (...) {
        fail(path, "point " + std::to_string(i) + ": expected numbers for x y z");
      }
    }
  } else {
    size_t stride = 0;
    std::vector<size_t> off(fields.size());
    for (size_t k = 0; k < fields.size(); ++k) {
      off[k] = stride;
      stride += size_t(sizes[k]) * size_t(counts[k]);
    }
    std::vector<char> row(stride);
    for (size_t i = 0; i < points; ++i) {
      if (!in.read(row.data(), std::streamsize(stride)))
        fail(path, "data: truncated binary data at point " + std::to_string(i));
      double xyz[3];
      int a = 0;
      for (int k : {ix, iy, iz}) {
        if (sizes[size_t(k)] == 4) {
          float f;
          std::memcpy(&f, row.data() + off[size_t(k)], 4);
          xyz[a++] = f;
        } else {
          std::memcpy(&xyz[a++], row.data() + off[size_t(k)], 8);
        }
      }
      if (const auto p = to_point(xyz)) out.push_back(*p);
    }
  }
  return out;
}

}  // namespace

std::vector<Vec3f> load_point_cloud(const std::filesystem::path& path) {
  const std::string ext = lower(path.extension().string());
  if (ext != ".ply" && ext != ".pcd") fail(path, "expected a .ply or .pcd point cloud");
  std::ifstream in(path, std::ios::binary);
  if (!in) fail(path, "cannot open the file");
  return ext == ".ply" ? load_ply(path, in) : load_pcd(path, in);
}

VoxelMap load_map(const std::filesystem::path& path, const VoxelMapConfig& config) {
  const std::string ext = lower(path.extension().string());
  if (ext == ".bt" || ext == ".ot") return load_octomap(path, config);
  if (ext != ".ply" && ext != ".pcd") fail(path, "expected a map file .bt, .ot, .ply or .pcd");
  const std::vector<Vec3f> points = load_point_cloud(path);
  if (points.empty()) fail(path, "expected at least one finite point");
  VoxelMap map(config);
  std::vector<VoxelIndex> voxels;
  voxels.reserve(points.size());
  for (size_t i = 0; i < points.size(); ++i) {
    const Vec3f& p = points[i];
    if (!(p.cwiseAbs().maxCoeff() <= kMaxCoordinateM))
      fail(path, "point " + std::to_string(i) + " (" + std::to_string(p.x()) + ", " + std::to_string(p.y()) + ", " +
                     std::to_string(p.z()) + "): expected coordinates within +-" +
                     std::to_string(int(kMaxCoordinateM)) + " m");
    voxels.push_back(map.geometry().index_of(p));
  }
  std::sort(voxels.begin(), voxels.end());
  voxels.erase(std::unique(voxels.begin(), voxels.end()), voxels.end());
  map.mark_occupied(voxels);
  return map;
}

}  // namespace travexplorer
