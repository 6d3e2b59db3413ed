#include "sim/trajectory.hpp"

#include <cmath>

namespace quadbench {

ReferenceSample SpiralReference::at(double t) const {
  const double c = std::cos(w_ * t), s = std::sin(w_ * t);
  ReferenceSample ref;
  ref.pos = {r_ * c, r_ * s, c_ * t};
  ref.vel = {-r_ * w_ * s, r_ * w_ * c, c_};
  ref.acc = {-r_ * w_ * w_ * c, -r_ * w_ * w_ * s, 0.0};
  return ref;
}

}  // namespace quadbench
