#include "control/smc.hpp"

#include <cmath>

#include "model/kmath.hpp"

namespace quadbench {

const ParamSpec& SmcController::Spec() {
  static const ParamSpec spec =
      build_spec("smc", {"gamma", "c1", "c2", "v", "N"}, {0.0, 0.0, 0.0, 0.001, 10.0},
                 {100.0, 100.0, 100.0, 100.0, 100.0});
  return spec;
}

double SmcController::law(int axis, const AxisSignals& s) const {
  const double gamma = gain(axis, 0), c1 = gain(axis, 1), c2 = gain(axis, 2), v = gain(axis, 3);
  const double sigma = gamma * s.e + s.de;
  return gamma * s.de + s.dd_ref + c1 * kmath::tanh(sigma / v) + c2 * sigma;
}

}  // namespace quadbench
