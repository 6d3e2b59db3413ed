#include "control/ibsc.hpp"

namespace quadbench {

const ParamSpec& IbscController::Spec() {
  static const ParamSpec spec = build_spec("ibsc", {"b1", "b2", "lambda", "N"},
                                           {0.0, 0.0, 0.0, 10.0}, {100.0, 100.0, 100.0, 100.0});
  return spec;
}

double IbscController::law(int axis, const AxisSignals& s) const {
  const double b1 = gain(axis, 0), b2 = gain(axis, 1), lambda = gain(axis, 2);
  const double e2 = s.de + b1 * s.e + lambda * s.xi;
  return (1.0 + lambda - b1 * b1) * s.e + s.dd_ref - b1 * lambda * s.xi + (b1 + b2) * e2;
}

}  // namespace quadbench
