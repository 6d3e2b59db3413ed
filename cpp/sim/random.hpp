// Seeded random streams that draw the same numbers on every platform.
#pragma once

#include <cmath>
#include <cstdint>
#include <random>

namespace quadbench {

// The seed of an independent stream for one scenario feature (gusts, each sensor
// group, ...): splitmix64 of the scenario seed and the feature's tag, so a
// feature's draws do not depend on which other features a scenario has.
inline std::uint64_t stream_seed(std::uint64_t seed, std::uint64_t tag) {
  std::uint64_t z = seed + 0x9E3779B97F4A7C15ull * (tag + 1);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

// mt19937_64 and its conversions are fixed bit for bit by the C++ standard (unlike
// std::uniform_real_distribution and std::normal_distribution), so uniform() is the
// same everywhere; normal() is Box-Muller on it (equal across platforms up to the
// last bits of log, sqrt and cos).
class Stream {
 public:
  explicit Stream(std::uint64_t seed) : rng_(seed) {}

  double uniform() { return static_cast<double>(rng_() >> 11) * 0x1.0p-53; }  // [0, 1)

  double normal() {
    if (has_spare_) {
      has_spare_ = false;
      return spare_;
    }
    constexpr double kTwoPi = 6.283185307179586;
    const double u1 = 1.0 - uniform();  // (0, 1]: log is finite
    const double u2 = uniform();
    const double r = std::sqrt(-2.0 * std::log(u1));
    spare_ = r * std::sin(kTwoPi * u2);
    has_spare_ = true;
    return r * std::cos(kTwoPi * u2);
  }

 private:
  std::mt19937_64 rng_;
  double spare_ = 0.0;
  bool has_spare_ = false;
};

}  // namespace quadbench
