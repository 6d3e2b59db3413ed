// Incremental nonlinear dynamic inversion on the angular acceleration (Smeur, de Croon
// and Chu, "Adaptive incremental nonlinear dynamic inversion for attitude control of
// micro air vehicles", JGCD 2016) under a flatness-based outer loop, beyond the paper's
// five laws. A full-state law: geo's outer loop and attitude error give a desired
// angular acceleration nu; the torque is the measured (filtered) rotors' torque plus
// J (nu - the measured, filtered angular acceleration). The exact law, as implemented,
// is in docs/model.md ("indi").
#pragma once

#include <Eigen/Core>
#include <vector>

#include "control/controller.hpp"

namespace quadbench {

class IndiController final : public Controller {
 public:
  // x.kx, x.kv, y.kx, y.kv, z.kx, z.kv, then kR, kOmega, N for phi, theta and psi.
  explicit IndiController(const std::vector<double>& gains);
  static const ParamSpec& Spec();
  const ParamSpec& spec() const override { return Spec(); }
  std::unique_ptr<ControlRun> start(const ControlContext& ctx) const override;

  Eigen::Vector3d kx, kv;      // position stiffness (1/s^2) and damping (1/s), per axis
  Eigen::Vector3d kR, kOmega;  // attitude stiffness (1/s^2) and damping (1/s), per axis
  // Per axis: the corner (rad/s) of the low-pass shared by that axis' angular acceleration
  // and rotor torque, and of the differentiators of the commanded attitude.
  Eigen::Vector3d N;
};

}  // namespace quadbench
