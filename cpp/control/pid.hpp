// Classical PID (Eq. 14/15): u = Kp e + Ki int(e) + Kd de.
// The attitude axes output torque directly, with no model terms.
#pragma once

#include <vector>

#include "control/axis_controller.hpp"

namespace quadbench {

class PidController final : public AxisController {
 public:
  static constexpr std::size_t kPerAxis = 4;
  explicit PidController(std::vector<double> gains)
      : AxisController(std::move(gains), kPerAxis) {}
  static const ParamSpec& Spec();
  const ParamSpec& spec() const override { return Spec(); }
  double law(int axis, const AxisSignals& s) const override;
  bool torque_output() const override { return true; }
};

}  // namespace quadbench
