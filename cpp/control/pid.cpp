#include "control/pid.hpp"

namespace quadbench {

const ParamSpec& PidController::Spec() {
  static const ParamSpec spec = build_spec(
      "pid", {"Kp", "Ki", "Kd", "N"}, {-10.0, -10.0, -10.0, 10.0}, {100.0, 100.0, 100.0, 100.0});
  return spec;
}

double PidController::law(int axis, const AxisSignals& s) const {
  const double Kp = gain(axis, 0), Ki = gain(axis, 1), Kd = gain(axis, 2);
  return Kp * s.e + Ki * s.xi + Kd * s.de;
}

}  // namespace quadbench
