#pragma once
// Open-addressing hash map from 64-bit keys to non-negative int32 values (KeyIndex's key ->
// bucket map, TER's expanded set). Linear probing over one power-of-two table of
// {key, value} entries (a lookup reads one cache line), backward-shift deletion (no
// tombstones), load factor <= 1/2.
// Invariant: every present key sits in the probe run that starts at its home slot, with no
// empty slot between its home and its position. find / insert / erase are O(1) expected and
// touch one or two cache lines (std::unordered_map: a modulo and a node per lookup).
#include <cstdint>
#include <vector>

#include "hashing.hpp"
#include "prefetch.hpp"

namespace replaycore {

class FlatKeyMap {
 public:
  static constexpr int32_t kEmpty = -1;

  FlatKeyMap() { reset(16); }

  size_t size() const { return size_; }

  // The value of `key`, or kEmpty.
  int32_t find(uint64_t key) const {
    for (size_t i = home(key);; i = (i + 1) & mask_) {
      const Entry& e = entries_[i];
      if (e.value == kEmpty) return kEmpty;
      if (e.key == key) return e.value;
    }
  }

  // Hints the line find(key) reads first.
  void prefetch_key(uint64_t key) const { prefetch(&entries_[home(key)]); }

  // The value slot of `key`, inserted holding kEmpty when absent (*inserted tells which).
  // The caller stores a value >= 0 there at once; the reference is valid until the next
  // insert, erase or clear.
  int32_t& find_or_insert(uint64_t key, bool* inserted) {
    if (2 * (size_ + 1) > entries_.size()) reset(2 * entries_.size());
    size_t i = home(key);
    for (; entries_[i].value != kEmpty; i = (i + 1) & mask_) {
      if (entries_[i].key == key) {
        *inserted = false;
        return entries_[i].value;
      }
    }
    ++size_;
    entries_[i].key = key;
    *inserted = true;
    return entries_[i].value;
  }

  void set(uint64_t key, int32_t value) {
    bool inserted;
    find_or_insert(key, &inserted) = value;
  }

  void erase(uint64_t key) {
    size_t i = home(key);
    for (;; i = (i + 1) & mask_) {
      if (entries_[i].value == kEmpty) return;
      if (entries_[i].key == key) break;
    }
    // Backward shift: pull later entries of the run into the hole unless their home lies
    // cyclically in (hole, entry].
    for (size_t j = (i + 1) & mask_; entries_[j].value != kEmpty; j = (j + 1) & mask_) {
      const size_t k = home(entries_[j].key);
      const bool stays = i <= j ? (i < k && k <= j) : (i < k || k <= j);
      if (!stays) {
        entries_[i] = entries_[j];
        i = j;
      }
    }
    entries_[i].value = kEmpty;
    --size_;
  }

  // Empties the map, keeping its table: O(table size).
  void clear() {
    for (Entry& e : entries_) e.value = kEmpty;
    size_ = 0;
  }

  // Calls f(key, value) for every entry, in table order.
  template <typename F>
  void for_each(F&& f) const {
    for (const Entry& e : entries_) {
      if (e.value != kEmpty) f(e.key, e.value);
    }
  }

 private:
  struct Entry {
    uint64_t key = 0;
    int32_t value = kEmpty;
  };

  size_t home(uint64_t key) const { return static_cast<size_t>(mix64(key)) & mask_; }

  // Rehashes into a table of `slots` (a power of two, > 2 * size_).
  void reset(size_t slots) {
    std::vector<Entry> old = std::move(entries_);
    entries_.assign(slots, Entry{});
    mask_ = slots - 1;
    size_ = 0;
    for (const Entry& e : old) {
      if (e.value != kEmpty) set(e.key, e.value);
    }
  }

  std::vector<Entry> entries_;
  size_t mask_ = 0;
  size_t size_ = 0;
};

}  // namespace replaycore
