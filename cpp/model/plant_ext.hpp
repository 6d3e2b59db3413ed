// The plant with the scenario file's physics beyond the paper: rotors that lag
// their commands (first order) and linear aerodynamic drag on the air-relative
// velocity (the path by which wind and gusts act). Integrated by the same RK4 as
// the paper's plant, with the rotor speeds as four more states; the paper's
// scenarios, which have neither, keep the 12-state path unchanged.
#pragma once

#include <Eigen/Core>

#include "model/mixing.hpp"
#include "model/plant.hpp"
#include "model/rk4.hpp"

namespace quadbench {

// The 12 plant states followed by the rotor speeds w1..w4 (rad/s).
using ExtState = Eigen::Matrix<double, 16, 1>;

struct PlantExtras {
  double motor_tau = 0.0;                          // s; 0 = rotors follow commands at once
  Eigen::Vector3d drag = Eigen::Vector3d::Zero();  // N per m/s of air-relative speed, per axis
  // The rigid-body equations (rigid_body.hpp) instead of Eq. 1's; rotor speeds then never
  // fall below 0, so U is what the clamped rotors give even without a speed cap.
  bool rigid_body = false;
};

// What one step holds fixed: the rotor speed commands (with rotor lag) or the inputs
// U and Wr themselves (without: as the paper's plant applies them, negative rotor
// thrust included), the air's velocity (mean wind plus gust, m/s) and the other
// disturbance (m/s^2, added to ddx, ddy, ddz).
struct ExtInput {
  Eigen::Vector4d w_cmd = Eigen::Vector4d::Zero();
  Inputs U = Inputs::Zero();
  double wr = 0.0;
  Eigen::Vector3d wind = Eigen::Vector3d::Zero();
  Eigen::Vector3d dist = Eigen::Vector3d::Zero();
};

// d/dt of the extended state. With rotor lag the thrust, torques and Wr come from
// the rotors' actual speeds, each relaxing to its command with time constant
// motor_tau; without (motor_tau = 0) the speeds are not states (derivative 0) and the
// step's U and Wr act as given.
inline ExtState ext_derivative(const QuadParams& p, double mass, const PlantExtras& x,
                               const ExtState& s, const ExtInput& in) {
  const State s12 = s.head<12>();
  PlantInput pin;
  if (x.motor_tau > 0.0) {
    const Eigen::Vector4d w = s.tail<4>();
    pin.U = inputs_from_speeds_squared(p, w.cwiseAbs2());
    pin.wr = -w[0] + w[1] - w[2] + w[3];
  } else {
    pin.U = in.U;
    pin.wr = in.wr;
  }
  pin.dist = in.dist;
  ExtState ds;
  ds.head<12>() = plant_derivative(p, mass, s12, pin);
  ds.segment<3>(6) -= (x.drag.array() * (s12.segment<3>(6) - in.wind).array()).matrix() * (1.0 / mass);
  if (x.motor_tau > 0.0)
    ds.tail<4>() = (in.w_cmd - s.tail<4>()) / x.motor_tau;
  else
    ds.tail<4>().setZero();
  return ds;
}

inline ExtState rk4_ext_step(const QuadParams& p, double mass, const PlantExtras& x,
                             const ExtState& s, const ExtInput& in, double dt) {
  return rk4_step([&](const ExtState& v) { return ext_derivative(p, mass, x, v, in); }, s, dt);
}

}  // namespace quadbench
