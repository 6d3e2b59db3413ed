// Integral backstepping (Eq. 48/50): xi = int(e); e2 = de + b1 e + lambda xi;
// u = (1 + lambda - b1^2) e + dd_ref - b1 lambda xi + (b1 + b2) e2.
#pragma once

#include <vector>

#include "control/axis_controller.hpp"

namespace quadbench {

class IbscController final : public AxisController {
 public:
  static constexpr std::size_t kPerAxis = 4;
  explicit IbscController(std::vector<double> gains)
      : AxisController(std::move(gains), kPerAxis) {}
  static const ParamSpec& Spec();
  const ParamSpec& spec() const override { return Spec(); }
  double law(int axis, const AxisSignals& s) const override;
};

}  // namespace quadbench
