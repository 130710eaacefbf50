#include "travexplorer/map/octomap_io.hpp"

#include <octomap/AbstractOcTree.h>
#include <octomap/OcTree.h>

#include <cmath>
#include <cstring>
#include <fstream>
#include <iterator>
#include <memory>
#include <sstream>
#include <string>

namespace travexplorer {

namespace {

constexpr int kTreeDepth = 16;                            // OctoMap's fixed depth
constexpr int32_t kKeyOffset = 32768;                     // OctoMap's tree_max_val: key = floor(c / res) + 2^15
constexpr uint64_t kMaxLoadedVoxels = uint64_t(1) << 30;  // refuse to expand beyond this
const char* const kBinaryHeader = "# Octomap OcTree binary file";
const char* const kFullHeader = "# Octomap OcTree file";

enum class Format { Binary, Full };

Format format_of(const std::filesystem::path& path, const char* what) {
  const std::string ext = path.extension().string();
  if (ext == ".bt") return Format::Binary;
  if (ext == ".ot") return Format::Full;
  throw InputError(path.string(), 0, "",
                   std::string(what) + ": extension must be .bt (binary) or .ot (full), got \"" + ext + "\"");
}

[[noreturn]] void corrupt(const std::filesystem::path& path, const std::string& why) {
  throw InputError(path.string(), 0, "", "not a valid OctoMap file: " + why);
}

struct Header {
  std::string id;
  uint64_t size = 0;
  double resolution_m = 0.0;
  size_t data_offset = 0;  // first byte of the node data
};

// Parses the text header the way OctoMap writes it: a magic first line, then
// "# comment" lines and the keywords id, size, res and data (data last).
Header parse_header(const std::string& bytes, Format format, const std::filesystem::path& path) {
  const std::string magic = format == Format::Binary ? kBinaryHeader : kFullHeader;
  if (bytes.compare(0, magic.size(), magic) != 0) corrupt(path, "first line must start with \"" + magic + "\"");
  size_t pos = bytes.find('\n');
  if (pos == std::string::npos) corrupt(path, "header ends after the first line");
  ++pos;
  Header h;
  bool have_id = false, have_size = false, have_res = false;
  while (true) {
    const size_t eol = bytes.find('\n', pos);
    if (eol == std::string::npos) corrupt(path, "header has no \"data\" line");
    const std::string line = bytes.substr(pos, eol - pos);
    pos = eol + 1;
    std::istringstream in(line);
    std::string key;
    if (!(in >> key) || key[0] == '#') continue;
    if (key == "data") break;
    if (key == "id") {
      have_id = bool(in >> h.id);
    } else if (key == "size") {
      long long s = -1;
      have_size = bool(in >> s) && s >= 0;
      h.size = uint64_t(std::max(0LL, s));
    } else if (key == "res") {
      have_res = bool(in >> h.resolution_m);
    }  // unknown keywords are skipped, as OctoMap does
  }
  if (!have_id) corrupt(path, "header has no id");
  if (!have_size) corrupt(path, "header has no valid size");
  if (!have_res || !(h.resolution_m > 0.0) || !std::isfinite(h.resolution_m))
    corrupt(path, "header resolution must be finite and > 0");
  if (h.id == "1") h.id = "OcTree";  // OctoMap's deprecated id
  if (format == Format::Full && h.id != "OcTree")
    corrupt(path, "tree type \"" + h.id + "\" is not supported (expected OcTree)");
  h.data_offset = pos;
  return h;
}

// Walks the node stream without building anything, so OctoMap's reader (which
// trusts its input) only ever sees well-formed data: checks truncation, depth,
// node count, finite values, and the number of voxels the leaves cover.
class StreamCheck {
 public:
  StreamCheck(const std::string& bytes, size_t offset, Format format) : bytes_(bytes), pos_(offset), format_(format) {}

  // Returns an empty string when the stream is well formed.
  std::string run(uint64_t expected_nodes) {
    if (expected_nodes == 0) return pos_ == bytes_.size() ? "" : "trailing bytes after an empty tree";
    nodes_ = 1;  // the root
    const bool ok = format_ == Format::Binary ? binary_node(0) : full_node(0);
    if (!ok) return error_;
    if (nodes_ != expected_nodes)
      return "header says " + std::to_string(expected_nodes) + " nodes, data has " + std::to_string(nodes_);
    if (pos_ != bytes_.size()) return std::to_string(bytes_.size() - pos_) + " trailing bytes after the tree";
    return "";
  }

 private:
  bool fail(const std::string& why) {
    error_ = why;
    return false;
  }
  bool read(void* out, size_t n) {
    if (bytes_.size() - pos_ < n) return fail("truncated node data");
    std::memcpy(out, bytes_.data() + pos_, n);
    pos_ += n;
    return true;
  }
  bool leaf(int depth) {
    voxels_ += uint64_t(1) << (3 * (kTreeDepth - depth));
    if (voxels_ > kMaxLoadedVoxels) return fail("leaves cover more than 2^30 voxels");
    return true;
  }
  // .bt: two bytes per inner node, 2 bits per child (01 occupied, 10 free, 11 inner).
  bool binary_node(int depth) {
    unsigned char b[2];
    if (!read(b, 2)) return false;
    if (b[0] == 0 && b[1] == 0) return fail("inner node without children");
    bool inner[8];
    for (int i = 0; i < 8; ++i) {
      const unsigned char byte = b[i / 4];
      const int lo = (byte >> (2 * (i % 4))) & 1, hi = (byte >> (2 * (i % 4) + 1)) & 1;
      inner[i] = lo && hi;
      if (lo || hi) ++nodes_;
      if ((lo != hi) && !leaf(depth + 1)) return false;
    }
    for (const bool is_inner : inner) {
      if (!is_inner) continue;
      if (depth + 1 >= kTreeDepth) return fail("inner node below the maximum depth");
      if (!binary_node(depth + 1)) return false;
    }
    return true;
  }
  // .ot (OcTree): float log-odds, then one byte of child-exists bits.
  bool full_node(int depth) {
    float value = 0.0f;
    unsigned char children = 0;
    if (!read(&value, sizeof(value)) || !read(&children, 1)) return false;
    if (!std::isfinite(value)) return fail("non-finite log-odds");
    if (children == 0) return leaf(depth);
    if (depth >= kTreeDepth) return fail("node below the maximum depth");
    for (int i = 0; i < 8; ++i) {
      if (!(children & (1u << i))) continue;
      ++nodes_;
      if (!full_node(depth + 1)) return false;
    }
    return true;
  }

  const std::string& bytes_;
  size_t pos_;
  Format format_;
  uint64_t nodes_ = 0;
  uint64_t voxels_ = 0;
  std::string error_;
};

std::string read_file_bytes(const std::filesystem::path& path) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) throw InputError(path.string(), 0, "", "no such file");
  if (std::filesystem::is_directory(path, ec)) throw InputError(path.string(), 0, "", "is a directory");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path.string(), 0, "", "cannot open for reading");
  std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (in.bad()) throw InputError(path.string(), 0, "", "read error");
  return bytes;
}

double probability(double log_odds) { return 1.0 / (1.0 + std::exp(-log_odds)); }

}  // namespace

void save_octomap(const VoxelMap& map, const std::filesystem::path& path) {
  const Format format = format_of(path, "save_octomap");
  const VoxelMapConfig& cfg = map.config();
  octomap::OcTree tree(cfg.resolution_m);
  tree.setProbHit(cfg.p_hit);
  tree.setProbMiss(cfg.p_miss);
  tree.setClampingThresMin(cfg.p_min);
  tree.setClampingThresMax(cfg.p_max);
  // Half a quantisation step below our threshold, so OctoMap's occupied test
  // (log-odds >= threshold) agrees with ours on every stored value.
  tree.setOccupancyThres(probability((double(map.cell_occupied()) - 0.5) / VoxelMap::kScale));

  bool in_range = true;
  map.for_each_known([&](const VoxelIndex& v, float log_odds) {
    const int32_t kx = v.x + kKeyOffset, ky = v.y + kKeyOffset, kz = v.z + kKeyOffset;
    if (kx < 0 || ky < 0 || kz < 0 || kx > 0xFFFF || ky > 0xFFFF || kz > 0xFFFF) {
      in_range = false;
      return;
    }
    tree.setNodeValue(octomap::OcTreeKey(octomap::key_type(kx), octomap::key_type(ky), octomap::key_type(kz)), log_odds,
                      /*lazy_eval=*/true);
  });
  if (!in_range)
    throw InputError(path.string(), 0, "", "save_octomap: map extends beyond OctoMap's +-32768-voxel key range");
  tree.updateInnerOccupancy();
  tree.prune();

  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out) throw InputError(path.string(), 0, "", "save_octomap: cannot open for writing");
  if (format == Format::Binary)
    tree.writeBinary(out);  // max-likelihood occupied/free bits, pruned
  else
    tree.write(out);
  out.flush();
  if (!out) throw InputError(path.string(), 0, "", "save_octomap: write failed");
}

VoxelMap load_octomap(const std::filesystem::path& path, const VoxelMapConfig& base) {
  const Format format = format_of(path, "load_octomap");
  const std::string bytes = read_file_bytes(path);
  const Header header = parse_header(bytes, format, path);
  if (const std::string why = StreamCheck(bytes, header.data_offset, format).run(header.size); !why.empty())
    corrupt(path, why);

  VoxelMapConfig cfg = base;
  cfg.resolution_m = header.resolution_m;
  if (Validation issue = cfg.validate())
    throw InputError(path.string(), 0, issue->field,
                     issue->message + " with the file's resolution " + std::to_string(header.resolution_m));
  VoxelMap map(cfg);
  if (header.size == 0) return map;

  // The data is well formed: let OctoMap parse it.
  std::istringstream in(bytes, std::ios::binary);
  std::unique_ptr<octomap::OcTree> tree;
  if (format == Format::Binary) {
    tree = std::make_unique<octomap::OcTree>(header.resolution_m);
    if (!tree->readBinary(in)) corrupt(path, "OctoMap's binary reader rejected it");
  } else {
    std::unique_ptr<octomap::AbstractOcTree> any(octomap::AbstractOcTree::read(in));
    auto* as_octree = dynamic_cast<octomap::OcTree*>(any.get());
    if (!as_octree) corrupt(path, "OctoMap's reader did not return an OcTree");
    (void)any.release();  // ownership moves to `tree` (as_octree is the same object)
    tree.reset(as_octree);
  }

  const float l_max = float(map.cell_max()) / VoxelMap::kScale;
  const float l_min = float(map.cell_min()) / VoxelMap::kScale;
  for (auto it = tree->begin_leafs(), end = tree->end_leafs(); it != end; ++it) {
    const octomap::OcTreeKey key = it.getIndexKey();  // lowest corner of the leaf
    const int32_t side = int32_t(1) << (kTreeDepth - int(it.getDepth()));
    IndexBox box;
    box.min = {int32_t(key[0]) - kKeyOffset, int32_t(key[1]) - kKeyOffset, int32_t(key[2]) - kKeyOffset};
    box.max = {box.min.x + side - 1, box.min.y + side - 1, box.min.z + side - 1};
    float value = it->getLogOdds();
    if (format == Format::Binary) value = tree->isNodeOccupied(*it) ? l_max : l_min;
    map.set_log_odds(box, value);
  }
  return map;
}

}  // namespace travexplorer
