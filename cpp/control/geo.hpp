// Geometric tracking control on SE(3) (Lee, Leok and McClamroch, "Geometric
// tracking control of a quadrotor UAV on SE(3)", CDC 2010), beyond the paper's
// five laws. A full-state law: it maps the measured state and the reference to
// U1..U4 directly, with its own filters for the commanded attitude's derivatives.
// The exact law, as implemented, is in docs/model.md ("geo").
#pragma once

#include <Eigen/Core>
#include <vector>

#include "control/controller.hpp"

namespace quadbench {

class GeoController final : public Controller {
 public:
  // x.kx, x.kv, y.kx, y.kv, z.kx, z.kv, then kR, kOmega, N for phi and theta, and
  // kR, kOmega for psi (its rates are the reference's own, so it needs no filter).
  explicit GeoController(const std::vector<double>& gains);
  static const ParamSpec& Spec();
  const ParamSpec& spec() const override { return Spec(); }
  std::unique_ptr<ControlRun> start(const ControlContext& ctx) const override;

  Eigen::Vector3d kx, kv;          // position stiffness (1/s^2) and damping (1/s), per axis
  Eigen::Vector3d kR, kOmega;  // attitude stiffness (1/s^2) and damping (1/s), per axis
  Eigen::Vector2d N;           // filter corners of phi_c, theta_c (rad/s)
};

}  // namespace quadbench
