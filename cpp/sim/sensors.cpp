#include "sim/sensors.hpp"

namespace quadbench {

SensorModel::SensorModel(const SensorConfig& cfg, std::uint64_t seed)
    : cfg_(cfg), noise_(seed), ring_(static_cast<std::size_t>(cfg.delay_steps + 1)) {}

SensorModel::Vec12 SensorModel::sample(const Vec12& truth) {
  Vec12 out = truth + cfg_.bias;
  for (int i = 0; i < 12; ++i)
    if (cfg_.noise_std[i] > 0.0) out[i] += cfg_.noise_std[i] * noise_.normal();
  return out;
}

const SensorModel::Vec12& SensorModel::measure(long k, const Vec12& truth) {
  const std::size_t n = ring_.size();
  ring_[static_cast<std::size_t>(k) % n] = truth;
  if (k == 0) {
    held_ = sample(truth);
    return held_;
  }
  const long j = k - cfg_.delay_steps;  // the step whose measurement arrives now
  if (j > 0 && j % cfg_.sample_steps == 0) held_ = sample(ring_[static_cast<std::size_t>(j) % n]);
  return held_;
}

}  // namespace quadbench
