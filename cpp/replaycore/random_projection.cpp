#include "random_projection.hpp"

#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

#include "hashing.hpp"
#include "rng.hpp"

namespace replaycore {

namespace {
constexpr double kEntryResolution = 1048576.0;  // 2^20: entries are multiples of 2^-20

template <typename T>
void to_double(const T* src, size_t n, double* dst) {
  for (size_t i = 0; i < n; ++i) dst[i] = static_cast<double>(src[i]);
}

// Quantised coordinate; non-finite or out-of-range values map to fixed sentinels.
int64_t quantise(double value, double scale) {
  const double scaled = value * scale;
  if (std::isnan(scaled)) return std::numeric_limits<int64_t>::min();
  if (scaled >= 9.2e18) return std::numeric_limits<int64_t>::max();
  if (scaled <= -9.2e18) return std::numeric_limits<int64_t>::min() + 1;
  return std::llround(scaled);
}
}  // namespace

RandomProjection::RandomProjection(int dim, int decimals, uint64_t seed)
    : dim_(dim), decimals_(decimals), seed_(seed), scale_(std::pow(10.0, decimals)) {
  if (dim < 1) throw std::invalid_argument("RandomProjection: dim must be >= 1, got " + std::to_string(dim));
  if (decimals < 0 || decimals > 15) {
    throw std::invalid_argument("RandomProjection: decimals must be in [0, 15], got " + std::to_string(decimals));
  }
}

void RandomProjection::on_bind(int64_t features) {
  Rng rng(seed_);
  const double stddev = 1.0 / std::sqrt(static_cast<double>(dim_));
  matrix_.resize(dim_, features);
  // Column-major fill order, fixed so that a seed always gives the same matrix.
  for (int64_t c = 0; c < features; ++c) {
    for (int r = 0; r < dim_; ++r) {
      matrix_(r, c) = std::round(rng.normal() * stddev * kEntryResolution) / kEntryResolution;
    }
  }
}

void RandomProjection::encode(const void* data, ObsDtype dtype, int64_t count, uint64_t* keys) const {
  require_bound();
  if (count <= 0) return;
  const int64_t features = this->features();
  const size_t n = static_cast<size_t>(features) * static_cast<size_t>(count);
  std::vector<double> values(n);
  switch (dtype) {
    case ObsDtype::uint8:
    case ObsDtype::boolean: to_double(static_cast<const uint8_t*>(data), n, values.data()); break;
    case ObsDtype::float32: to_double(static_cast<const float*>(data), n, values.data()); break;
  }
  const Eigen::Map<const Eigen::MatrixXd> observations(values.data(), features, count);
  const Eigen::MatrixXd projected = matrix_ * observations;  // dim x count, one product
  for (int64_t i = 0; i < count; ++i) {
    uint64_t h = 0x0123456789ABCDEFULL ^ static_cast<uint64_t>(dim_);
    for (int r = 0; r < dim_; ++r) {
      h = hash_combine(h, static_cast<uint64_t>(quantise(projected(r, i), scale_)));
    }
    keys[i] = h;
  }
}

}  // namespace replaycore
