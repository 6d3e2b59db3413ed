#include "control/bsc.hpp"

namespace quadbench {

const ParamSpec& BscController::Spec() {
  static const ParamSpec spec =
      build_spec("bsc", {"a1", "a2", "N"}, {0.0, 0.0, 10.0}, {100.0, 100.0, 100.0});
  return spec;
}

double BscController::law(int axis, const AxisSignals& s) const {
  const double a1 = gain(axis, 0), a2 = gain(axis, 1);
  const double e2 = s.de + a1 * s.e;
  return s.e + s.dd_ref + a1 * s.de + a2 * e2;
}

}  // namespace quadbench
