#include "sim/cost.hpp"

#include <algorithm>

namespace quadbench {

double stable_itse_bound(double duration, double pos_bound, double tilt_limit, double yaw_bound) {
  constexpr double kHalfPi = 1.5707963267948966;
  const double att = kHalfPi + tilt_limit;
  const double e_max = pos_bound * pos_bound + 2.0 * att * att + yaw_bound * yaw_bound;
  return e_max * duration * duration / 2.0;
}

double divergence_penalty(double t_end, double duration, double bound) {
  return bound * (2.0 - std::clamp(t_end / duration, 0.0, 1.0));
}

}  // namespace quadbench
