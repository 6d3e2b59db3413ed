#include "control/axis_controller.hpp"

#include "control/axis_loop.hpp"

namespace quadbench {

std::unique_ptr<ControlRun> AxisController::start(const ControlContext& ctx) const {
  if (ctx.exact_position_rates) return std::make_unique<ExactRatesAxisLoop>(*this, ctx);
  return std::make_unique<AxisLoop>(*this, ctx);
}

}  // namespace quadbench
