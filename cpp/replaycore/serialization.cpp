#include "serialization.hpp"

#include <algorithm>
#include <cerrno>
#include <cstring>

namespace replaycore {

void StreamHash::absorb(uint64_t word) {
  state_ = (state_ ^ word) * 0xFF51AFD7ED558CCDULL;
  state_ ^= state_ >> 32;
}

void StreamHash::update(const void* data, size_t n) {
  const auto* bytes = static_cast<const uint8_t*>(data);
  length_ += n;
  while (n > 0 && pending_size_ > 0) {  // top up a partial word first
    pending_[pending_size_++] = *bytes++;
    --n;
    if (pending_size_ == 8) {
      uint64_t word;
      std::memcpy(&word, pending_, 8);
      absorb(word);
      pending_size_ = 0;
    }
  }
  if (pending_size_ > 0) return;  // all input went into the partial word
  for (; n >= 8; n -= 8, bytes += 8) {
    uint64_t word;
    std::memcpy(&word, bytes, 8);
    absorb(word);
  }
  std::memcpy(pending_, bytes, n);
  pending_size_ = n;
}

uint64_t StreamHash::digest() const {
  StreamHash copy = *this;
  uint64_t tail = 0;
  std::memcpy(&tail, copy.pending_, copy.pending_size_);
  copy.absorb(tail ^ (copy.length_ * 0x9E3779B97F4A7C15ULL));
  uint64_t x = copy.state_;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ULL;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBULL;
  return x ^ (x >> 31);
}

void MemorySink::write(const void* data, size_t n) {
  if (n > capacity_ - used_) throw std::logic_error("MemorySink overflow: the size pass and the write pass differ");
  std::memcpy(data_ + used_, data, n);
  used_ += n;
}

FileSink::FileSink(const std::string& path) : file_(path, std::ios::binary | std::ios::trunc), path_(path) {
  if (!file_) throw std::invalid_argument("cannot open '" + path + "' for writing: " + std::strerror(errno));
}

void FileSink::write(const void* data, size_t n) {
  file_.write(static_cast<const char*>(data), static_cast<std::streamsize>(n));
  if (!file_) throw std::runtime_error("writing '" + path_ + "' failed (disk full?)");
}

void FileSink::close() {
  file_.flush();
  file_.close();
  if (!file_) throw std::runtime_error("closing '" + path_ + "' failed");
}

void MemorySource::read(void* data, size_t n) {
  if (n > size_ - position_) throw std::invalid_argument("truncated replaycore checkpoint");
  std::memcpy(data, data_ + position_, n);
  position_ += n;
}

FileSource::FileSource(const std::string& path) : file_(path, std::ios::binary), path_(path) {
  if (!file_) throw std::invalid_argument("cannot open '" + path + "' for reading: " + std::strerror(errno));
  file_.seekg(0, std::ios::end);
  size_ = static_cast<uint64_t>(file_.tellg());
  file_.seekg(0, std::ios::beg);
}

void FileSource::read(void* data, size_t n) {
  if (n > size_ - position_) throw std::invalid_argument("truncated replaycore checkpoint: '" + path_ + "'");
  file_.read(static_cast<char*>(data), static_cast<std::streamsize>(n));
  if (!file_) throw std::runtime_error("reading '" + path_ + "' failed");
  position_ += n;
}

void FileSource::rewind() {
  file_.clear();
  file_.seekg(0, std::ios::beg);
  position_ = 0;
}

void Writer::begin(uint64_t payload_bytes, uint32_t version) {
  sink_.write(kCheckpointMagic, 8);
  sink_.write(&version, 4);
  sink_.write(&payload_bytes, 8);
}

void Writer::finish() {
  const uint64_t checksum = hash_.digest();
  sink_.write(&checksum, 8);
}

Reader::Reader(Source& source) : source_(source) {
  if (source.remaining() < kCheckpointHeaderBytes) {
    throw std::invalid_argument("not a replaycore checkpoint: it is shorter than the header (" +
                                std::to_string(source.remaining()) + " bytes)");
  }
  char magic[8];
  source.read(magic, 8);
  if (std::memcmp(magic, kCheckpointMagic, 8) != 0) {
    throw std::invalid_argument("not a replaycore checkpoint (the file does not start with 'RPLYCORE')");
  }
  uint32_t version;
  source.read(&version, 4);
  if (version < kOldestCheckpointVersion || version > kCheckpointVersion) {
    throw std::invalid_argument("replaycore checkpoint format version " + std::to_string(version) +
                                " is not supported; this replaycore reads versions " +
                                std::to_string(kOldestCheckpointVersion) + " to " + std::to_string(kCheckpointVersion));
  }
  version_ = version;
  uint64_t payload;
  source.read(&payload, 8);
  if (source.remaining() != payload + kCheckpointTrailerBytes) {
    throw std::invalid_argument("truncated or padded replaycore checkpoint: the header announces " +
                                std::to_string(payload + kCheckpointTrailerBytes) + " more bytes, found " +
                                std::to_string(source.remaining()));
  }
  StreamHash hash;
  std::vector<uint8_t> chunk(1 << 20);
  for (uint64_t left = payload; left > 0;) {
    const size_t n = static_cast<size_t>(std::min<uint64_t>(left, chunk.size()));
    source.read(chunk.data(), n);
    hash.update(chunk.data(), n);
    left -= n;
  }
  uint64_t checksum;
  source.read(&checksum, 8);
  if (checksum != hash.digest()) {
    throw std::invalid_argument("corrupted replaycore checkpoint: the checksum does not match the contents");
  }
  source.rewind();
  source.read(magic, 8);
  source.read(&version, 4);
  source.read(&payload, 8);
  remaining_payload_ = payload;
}

}  // namespace replaycore
