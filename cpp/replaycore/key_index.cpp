#include "key_index.hpp"

#include <stdexcept>

namespace replaycore {

KeyIndex::KeyIndex(int64_t capacity)
    : bucket_of_slot_(static_cast<size_t>(capacity), kAbsent), pos_in_bucket_(static_cast<size_t>(capacity), 0) {
  if (capacity <= 0) throw std::invalid_argument("KeyIndex: capacity must be positive");
}

int32_t KeyIndex::insert(int64_t slot, uint64_t key, bool* created) {
  auto [it, is_new] = bucket_of_key_.try_emplace(key, kAbsent);
  if (is_new) {
    int32_t id;
    if (!free_buckets_.empty()) {
      id = free_buckets_.back();
      free_buckets_.pop_back();
    } else {
      id = static_cast<int32_t>(buckets_.size());
      buckets_.emplace_back();
    }
    Bucket& bucket = buckets_[static_cast<size_t>(id)];
    bucket.key = key;
    bucket.replays = 0;
    bucket.dense_pos = static_cast<int32_t>(dense_.size());
    dense_.push_back(id);
    it->second = id;
  }
  const int32_t id = it->second;
  Bucket& bucket = buckets_[static_cast<size_t>(id)];
  pos_in_bucket_[static_cast<size_t>(slot)] = static_cast<int32_t>(bucket.slots.size());
  bucket.slots.push_back(static_cast<int32_t>(slot));
  bucket_of_slot_[static_cast<size_t>(slot)] = id;
  ++num_slots_;
  if (created) *created = is_new;
  return id;
}

int32_t KeyIndex::erase(int64_t slot, bool* removed) {
  const int32_t id = bucket_of_slot_[static_cast<size_t>(slot)];
  Bucket& bucket = buckets_[static_cast<size_t>(id)];
  // Swap-remove the slot from its bucket and repoint the slot that moved into its place.
  const int32_t pos = pos_in_bucket_[static_cast<size_t>(slot)];
  const int32_t moved = bucket.slots.back();
  bucket.slots[static_cast<size_t>(pos)] = moved;
  pos_in_bucket_[static_cast<size_t>(moved)] = pos;
  bucket.slots.pop_back();
  bucket_of_slot_[static_cast<size_t>(slot)] = kAbsent;
  --num_slots_;

  const bool emptied = bucket.slots.empty();
  if (emptied) {
    // Swap-remove the bucket from the dense array; the key leaves the index now, not later.
    const int32_t last = dense_.back();
    dense_[static_cast<size_t>(bucket.dense_pos)] = last;
    buckets_[static_cast<size_t>(last)].dense_pos = bucket.dense_pos;
    dense_.pop_back();
    bucket.dense_pos = kAbsent;
    bucket_of_key_.erase(bucket.key);
    free_buckets_.push_back(id);
  }
  if (removed) *removed = emptied;
  return id;
}

int64_t KeyIndex::draw_slot(Rng& rng) const {
  const int32_t id = dense_[static_cast<size_t>(rng.below(dense_.size()))];
  return draw_slot_in(id, rng);
}

int64_t KeyIndex::draw_slot_in(int32_t bucket, Rng& rng) const {
  const auto& slots = buckets_[static_cast<size_t>(bucket)].slots;
  return slots[static_cast<size_t>(rng.below(slots.size()))];
}

int32_t KeyIndex::find(uint64_t key) const {
  const auto it = bucket_of_key_.find(key);
  return it == bucket_of_key_.end() ? kAbsent : it->second;
}

uint64_t KeyIndex::key_at(int64_t dense_position) const {
  return buckets_[static_cast<size_t>(dense_[static_cast<size_t>(dense_position)])].key;
}

void KeyIndex::copy_keys(uint64_t* out) const {
  for (size_t i = 0; i < dense_.size(); ++i) out[i] = buckets_[static_cast<size_t>(dense_[i])].key;
}

void KeyIndex::copy_replay_counts(int64_t* out) const {
  for (size_t i = 0; i < dense_.size(); ++i) out[i] = buckets_[static_cast<size_t>(dense_[i])].replays;
}

}  // namespace replaycore
