#include "control/ismc.hpp"

#include <cmath>

#include "model/kmath.hpp"

namespace quadbench {

const ParamSpec& IsmcController::Spec() {
  static const ParamSpec spec =
      build_spec("ismc", {"beta", "d1", "d2", "d3", "v", "N"}, {0.0, 0.0, 0.0, 0.0, 0.001, 10.0},
                 {100.0, 100.0, 100.0, 100.0, 100.0, 100.0});
  return spec;
}

double IsmcController::law(int axis, const AxisSignals& s) const {
  const double beta = gain(axis, 0), d1 = gain(axis, 1), d2 = gain(axis, 2), d3 = gain(axis, 3),
               v = gain(axis, 4);
  const double sigma = beta * s.e + s.de + d1 * s.xi;
  return beta * s.de + s.dd_ref + d1 * s.e + d2 * kmath::tanh(sigma / v) + d3 * sigma;
}

}  // namespace quadbench
