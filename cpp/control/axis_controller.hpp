// The five laws of Sec. 3 share one structure: six single-axis laws (x, y, z, phi,
// theta, psi), each fed the axis' error e, its filtered derivative de, its integral
// xi and the reference's second derivative, inside the loop of Eqs. 2-13 (position
// laws -> commanded attitude -> attitude laws -> U). The loop lives here, in
// AxisController::start(); a law only supplies law().
#pragma once

#include <vector>

#include "control/controller.hpp"

namespace quadbench {

struct AxisSignals {
  double e = 0.0;       // reference - measured
  double de = 0.0;      // filtered derivative of e (Eq. 13)
  double xi = 0.0;      // integral of e
  double dd_ref = 0.0;  // second derivative of the reference
};

class AxisController : public Controller {
 public:
  // Position axes: the virtual acceleration u (m/s^2). Attitude axes: the
  // commanded angular acceleration (rad/s^2) unless torque_output() is true.
  virtual double law(int axis, const AxisSignals& sig) const = 0;

  // PID drives the attitude axes' torques directly (Eq. 15); the model-based
  // laws give an angular acceleration that the loop turns into torque.
  virtual bool torque_output() const { return false; }

  // The axis' filter corner N, rad/s (its last parameter).
  double corner(int axis) const { return gain(axis, per_axis_ - 1); }

  // The loop of Sec. 3 with this law's filters and integrators, at rest.
  std::unique_ptr<ControlRun> start(const ControlContext& ctx) const final;

 protected:
  AxisController(std::vector<double> gains, std::size_t per_axis)
      : gains_(std::move(gains)), per_axis_(per_axis) {}
  double gain(int axis, std::size_t i) const { return gains_[axis * per_axis_ + i]; }

 private:
  std::vector<double> gains_;
  std::size_t per_axis_;
};

}  // namespace quadbench
