// Sliding mode (Eq. 56/57 with the tanh switching of Eq. 66):
// s = gamma e + de; u = gamma de + dd_ref + c1 tanh(s / v) + c2 s.
#pragma once

#include <vector>

#include "control/axis_controller.hpp"

namespace quadbench {

class SmcController final : public AxisController {
 public:
  static constexpr std::size_t kPerAxis = 5;
  explicit SmcController(std::vector<double> gains)
      : AxisController(std::move(gains), kPerAxis) {}
  static const ParamSpec& Spec();
  const ParamSpec& spec() const override { return Spec(); }
  double law(int axis, const AxisSignals& s) const override;
};

}  // namespace quadbench
