#include "control/axis_controller.hpp"

#include "control/axis_loop.hpp"

namespace quadbench {

std::unique_ptr<ControlRun> AxisController::start(const ControlContext& ctx) const {
  return std::make_unique<AxisLoop>(*this, ctx);
}

}  // namespace quadbench
