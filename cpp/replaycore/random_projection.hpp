#pragma once
// Random-projection state keys (as in the TER code): key = hash(round(P x, decimals)),
// with P a seeded dim x features Gaussian matrix of standard deviation 1/sqrt(dim).
//
// Exactness: P's entries are rounded to multiples of 2^-20, so for integer-valued
// observations (uint8, bool, and float32 holding small integers) every product and partial
// sum is a dyadic rational that double holds exactly while features * 255 * 2^23 < 2^53.
// The projection is then independent of summation order, and the same observation gets the
// same key whether it comes alone or inside a batch. For general float32 values the key is
// subject to floating-point rounding; use ExactHash for discrete float observations.
//
// Cost: one (dim x features) * (features x count) matrix product per batch.
#include <Eigen/Dense>

#include "state_encoder.hpp"

namespace replaycore {

class RandomProjection final : public StateEncoder {
 public:
  RandomProjection(int dim, int decimals, uint64_t seed);

  void encode(const void* data, ObsDtype dtype, int64_t count, uint64_t* keys) const override;

  int dim() const { return dim_; }
  int decimals() const { return decimals_; }
  uint64_t seed() const { return seed_; }
  // The projection matrix (dim x features); empty before bind_features().
  const Eigen::MatrixXd& matrix() const { return matrix_; }

 protected:
  void on_bind(int64_t features) override;

 private:
  int dim_;
  int decimals_;
  uint64_t seed_;
  double scale_;  // 10^decimals
  Eigen::MatrixXd matrix_;
};

}  // namespace replaycore
