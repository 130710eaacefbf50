#pragma once
/// World <-> voxel index conversion and sparse block storage of dense voxels.

#include <array>
#include <cmath>
#include <memory>
#include <vector>

#include "travexplorer/core/error.hpp"
#include "travexplorer/core/internal/block_table.hpp"
#include "travexplorer/core/types.hpp"

namespace travexplorer {

/// Resolution and the world <-> index mapping shared by every layer.
/// The grid origin is the world origin; voxel (i,j,k) has its centre at
/// ((i+0.5) r, (j+0.5) r, (k+0.5) r).
class GridGeometry {
 public:
  GridGeometry() = default;
  explicit GridGeometry(double resolution_m) : resolution_m_(resolution_m), inv_(1.0 / resolution_m) {
    TRAVEXPLORER_ASSERT(resolution_m > 0.0 && std::isfinite(resolution_m), "resolution must be positive and finite");
  }
  [[nodiscard]] double resolution_m() const { return resolution_m_; }
  [[nodiscard]] VoxelIndex index_of(const Vec3& p_world) const {
    return {int32_t(std::floor(p_world.x() * inv_)), int32_t(std::floor(p_world.y() * inv_)),
            int32_t(std::floor(p_world.z() * inv_))};
  }
  [[nodiscard]] VoxelIndex index_of(const Vec3f& p_world) const { return index_of(Vec3(p_world.cast<double>())); }
  [[nodiscard]] Vec3 center_of(const VoxelIndex& v) const {
    return {(v.x + 0.5) * resolution_m_, (v.y + 0.5) * resolution_m_, (v.z + 0.5) * resolution_m_};
  }
  /// Voxels needed to cover `length_m` (ceil), e.g. an inflation radius.
  [[nodiscard]] int32_t voxels_for(double length_m) const { return int32_t(std::ceil(length_m * inv_ - 1e-9)); }

 private:
  double resolution_m_ = 0.05;
  double inv_ = 20.0;
};

/// Sparse blocks of dense voxels: a hash table from block index to a block of
/// kSide^3 values of T. Memory grows with the touched volume; access is O(1).
/// Blocks are never freed individually (clear() frees all), so pointers to a
/// block's data stay valid while the grid lives. Move-only; copy with clone().
/// Not thread-safe for concurrent writes; concurrent reads are safe.
template <typename T, int kBlockBits = 3>
class BlockGrid {
 public:
  static constexpr int kBits = kBlockBits;
  static constexpr int kSide = 1 << kBlockBits;
  static constexpr int kVoxelsPerBlock = kSide * kSide * kSide;
  static constexpr int kMask = kSide - 1;

  struct Block {
    VoxelIndex index;  ///< block index (voxel index >> kBlockBits)
    std::array<T, kVoxelsPerBlock> data;
  };

  explicit BlockGrid(T empty_value = T{}) : empty_value_(empty_value) {}
  BlockGrid(BlockGrid&&) noexcept = default;
  BlockGrid& operator=(BlockGrid&&) noexcept = default;
  BlockGrid(const BlockGrid&) = delete;
  BlockGrid& operator=(const BlockGrid&) = delete;

  [[nodiscard]] BlockGrid clone() const {
    BlockGrid out(empty_value_);
    for (const auto& b : blocks_) {
      out.table_.insert(b->index, uint32_t(out.blocks_.size()));
      out.blocks_.push_back(std::make_unique<Block>(*b));
    }
    return out;
  }

  [[nodiscard]] static VoxelIndex block_of(const VoxelIndex& v) {
    return {v.x >> kBlockBits, v.y >> kBlockBits, v.z >> kBlockBits};
  }
  [[nodiscard]] static int offset_of(const VoxelIndex& v) {
    return (v.x & kMask) | ((v.y & kMask) << kBlockBits) | ((v.z & kMask) << (2 * kBlockBits));
  }
  [[nodiscard]] static VoxelIndex voxel_of(const VoxelIndex& block, int offset) {
    return {(block.x << kBlockBits) | (offset & kMask), (block.y << kBlockBits) | ((offset >> kBlockBits) & kMask),
            (block.z << kBlockBits) | (offset >> (2 * kBlockBits))};
  }

  /// Value at v, or the empty value where no block is allocated.
  [[nodiscard]] T get(const VoxelIndex& v) const {
    const T* p = find(v);
    return p ? *p : empty_value_;
  }
  /// Pointer to v's value, or nullptr where no block is allocated.
  [[nodiscard]] const T* find(const VoxelIndex& v) const {
    const uint32_t s = table_.find(block_of(v));
    return s == internal::BlockTable::kNone ? nullptr : &blocks_[s]->data[offset_of(v)];
  }
  [[nodiscard]] T* find(const VoxelIndex& v) {
    const uint32_t s = table_.find(block_of(v));
    return s == internal::BlockTable::kNone ? nullptr : &blocks_[s]->data[offset_of(v)];
  }
  /// Reference to v's value, allocating its block (filled with the empty value).
  T& at(const VoxelIndex& v) { return allocate_block(block_of(v)).data[offset_of(v)]; }

  /// The block with this block index, allocated on first use.
  Block& allocate_block(const VoxelIndex& block_index) {
    const uint32_t s = table_.find(block_index);
    if (s != internal::BlockTable::kNone) return *blocks_[s];
    auto b = std::make_unique<Block>();
    b->index = block_index;
    b->data.fill(empty_value_);
    table_.insert(block_index, uint32_t(blocks_.size()));
    blocks_.push_back(std::move(b));
    return *blocks_.back();
  }
  [[nodiscard]] const Block* find_block(const VoxelIndex& block_index) const {
    const uint32_t s = table_.find(block_index);
    return s == internal::BlockTable::kNone ? nullptr : blocks_[s].get();
  }
  [[nodiscard]] Block* find_block(const VoxelIndex& block_index) {
    const uint32_t s = table_.find(block_index);
    return s == internal::BlockTable::kNone ? nullptr : blocks_[s].get();
  }

  /// Calls f(VoxelIndex, T&) for every voxel of every allocated block.
  template <typename F>
  void for_each(F&& f) {
    for (auto& b : blocks_)
      for (int o = 0; o < kVoxelsPerBlock; ++o) f(voxel_of(b->index, o), b->data[o]);
  }
  template <typename F>
  void for_each(F&& f) const {
    for (const auto& b : blocks_)
      for (int o = 0; o < kVoxelsPerBlock; ++o) f(voxel_of(b->index, o), b->data[o]);
  }

  [[nodiscard]] size_t num_blocks() const { return blocks_.size(); }
  [[nodiscard]] size_t num_voxels() const { return blocks_.size() * kVoxelsPerBlock; }
  [[nodiscard]] const std::vector<std::unique_ptr<Block>>& blocks() const { return blocks_; }
  [[nodiscard]] T empty_value() const { return empty_value_; }
  /// Bytes held: block payloads plus the table (excludes allocator overhead).
  [[nodiscard]] size_t memory_bytes() const {
    return blocks_.size() * sizeof(Block) + blocks_.capacity() * sizeof(void*) + table_.memory_bytes();
  }
  void clear() {
    blocks_.clear();
    table_.clear();
  }

 private:
  T empty_value_;
  internal::BlockTable table_;
  std::vector<std::unique_ptr<Block>> blocks_;
};

}  // namespace travexplorer
