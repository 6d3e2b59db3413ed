// Backstepping (Eq. 31/33): e2 = de + a1 e; u = e + dd_ref + a1 de + a2 e2.
#pragma once

#include <vector>

#include "control/axis_controller.hpp"

namespace quadbench {

class BscController final : public AxisController {
 public:
  static constexpr std::size_t kPerAxis = 3;
  explicit BscController(std::vector<double> gains)
      : AxisController(std::move(gains), kPerAxis) {}
  static const ParamSpec& Spec();
  const ParamSpec& spec() const override { return Spec(); }
  double law(int axis, const AxisSignals& s) const override;
};

}  // namespace quadbench
