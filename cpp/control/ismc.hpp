// Integral sliding mode (Eq. 64/65 with Eq. 66): s = beta e + de + d1 int(e);
// u = beta de + dd_ref + d1 e + d2 tanh(s / v) + d3 s.
#pragma once

#include <vector>

#include "control/axis_controller.hpp"

namespace quadbench {

class IsmcController final : public AxisController {
 public:
  static constexpr std::size_t kPerAxis = 6;
  explicit IsmcController(std::vector<double> gains)
      : AxisController(std::move(gains), kPerAxis) {}
  static const ParamSpec& Spec();
  const ParamSpec& spec() const override { return Spec(); }
  double law(int axis, const AxisSignals& s) const override;
};

}  // namespace quadbench
