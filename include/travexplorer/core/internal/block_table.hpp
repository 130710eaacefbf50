#pragma once
/// Open-addressing hash table from a block index to a dense slot number.
/// Flat arrays, linear probing, load factor <= 1/2; no per-entry allocation.

#include <cstdint>
#include <vector>

#include "travexplorer/core/types.hpp"

namespace travexplorer::internal {

class BlockTable {
 public:
  static constexpr uint32_t kNone = 0xFFFFFFFFu;

  BlockTable() { rehash(64); }

  /// Slot of `key`, or kNone.
  [[nodiscard]] uint32_t find(const VoxelIndex& key) const {
    const uint64_t packed = pack_index(key);
    for (size_t i = size_t(hash_index(key)) & mask_;; i = (i + 1) & mask_) {
      const uint32_t s = slots_[i];
      if (s == kNone) return kNone;
      if (keys_[i] == packed) return s;
    }
  }

  /// Inserts key -> slot; the key must be absent.
  void insert(const VoxelIndex& key, uint32_t slot) {
    if ((size_ + 1) * 2 > slots_.size()) rehash(slots_.size() * 2);
    place(pack_index(key), hash_index(key), slot);
    ++size_;
  }

  void clear() {
    std::fill(slots_.begin(), slots_.end(), kNone);
    size_ = 0;
  }
  [[nodiscard]] size_t size() const { return size_; }
  [[nodiscard]] size_t memory_bytes() const {
    return slots_.capacity() * sizeof(uint32_t) + keys_.capacity() * sizeof(uint64_t) +
           hashes_.capacity() * sizeof(uint64_t);
  }

 private:
  void place(uint64_t packed, uint64_t hash, uint32_t slot) {
    size_t i = size_t(hash) & mask_;
    while (slots_[i] != kNone) i = (i + 1) & mask_;
    slots_[i] = slot;
    keys_[i] = packed;
    hashes_[i] = hash;
  }
  void rehash(size_t capacity) {
    std::vector<uint32_t> old_slots = std::move(slots_);
    std::vector<uint64_t> old_keys = std::move(keys_);
    std::vector<uint64_t> old_hashes = std::move(hashes_);
    slots_.assign(capacity, kNone);
    keys_.assign(capacity, 0);
    hashes_.assign(capacity, 0);
    mask_ = capacity - 1;
    for (size_t i = 0; i < old_slots.size(); ++i)
      if (old_slots[i] != kNone) place(old_keys[i], old_hashes[i], old_slots[i]);
  }

  std::vector<uint32_t> slots_;
  std::vector<uint64_t> keys_;
  std::vector<uint64_t> hashes_;
  size_t mask_ = 0;
  size_t size_ = 0;
};

}  // namespace travexplorer::internal
