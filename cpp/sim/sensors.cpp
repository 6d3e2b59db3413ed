#include "sim/sensors.hpp"

namespace quadbench {

SensorModel::SensorModel(const SensorConfig& cfg, std::uint64_t seed)
    : cfg_(cfg), noise_(seed), ring_(static_cast<std::size_t>(cfg.max_delay() + 1)) {}

const SensorModel::Vec12& SensorModel::measure(long k, const Vec12& truth) {
  const std::size_t n = ring_.size();
  ring_[static_cast<std::size_t>(k) % n] = truth;
  for (int i = 0; i < 12; ++i) {
    if (!cfg_.event(i, k)) continue;
    const long j = k == 0 ? 0 : k - cfg_.timing(i).delay_steps;  // whose measurement arrives
    double v = ring_[static_cast<std::size_t>(j) % n][i] + cfg_.bias[i];
    if (cfg_.noise_std[i] > 0.0) v += cfg_.noise_std[i] * noise_.normal();
    held_[i] = v;
  }
  return held_;
}

}  // namespace quadbench
