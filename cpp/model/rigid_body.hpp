// A vehicle as built (docs/model.md, "The rigid-body plant"): the Newton-Euler equations of
// a rigid body with four rotors, beside Eq. 1's small-angle model. The attitude is a unit
// quaternion and the angular velocity the body's own (not the Euler angles' rates); the
// thrust acts along the body z axis; the rotors' gyroscopic moment follows from their spin
// directions. Rotor lag and linear drag act as in the extended paper plant (plant_ext.hpp).
#pragma once

#include <Eigen/Core>

#include "model/params.hpp"
#include "model/plant.hpp"
#include "model/plant_ext.hpp"

namespace quadbench {

// r = [x, y, z, vx, vy, vz, qw, qx, qy, qz, p, q, r, w1, w2, w3, w4]: position and velocity
// in the world frame (z up), the body-to-world rotation as a unit quaternion (Hamilton,
// scalar first), the body angular velocity in body axes, the rotor speeds (rad/s).
using RigidState = Eigen::Matrix<double, 17, 1>;

// Rotor i's spin about body z (+1: counter-clockwise seen from above). The yaw mixing
// U4 = km (w2^2 + w4^2 - w1^2 - w3^2) makes rotors 2 and 4 push the body about +z, so they
// spin about -z; their angular momentum is Jr sum(spin_i w_i) e3 = -Jr Wr e3.
inline constexpr double kRotorSpin[4] = {1.0, -1.0, 1.0, -1.0};

// d/dt of the rigid-body state under the step's held input `in` (as ExtInput: with rotor
// lag the wrench and the rotors' momentum come from the state's rotor speeds, which relax
// to in.w_cmd; without, in.U and in.wr act as given and the speeds' derivative is 0).
RigidState rigid_derivative(const QuadParams& p, double mass, const PlantExtras& x,
                            const RigidState& s, const ExtInput& in);

// One RK4 step of rigid_derivative, the quaternion renormalised after it.
RigidState rk4_rigid_step(const QuadParams& p, double mass, const PlantExtras& x,
                          const RigidState& s, const ExtInput& in, double dt);

// The rigid-body state of a 12-state s (ZYX Euler angles and their rates, as Eq. 1's state
// and every law's input) with the rotors at `rotor_speed`.
RigidState rigid_from_state(const State& s, double rotor_speed);

// The 12-state a law sees of r: position, ZYX Euler angles (phi, theta from the quaternion;
// psi unwrapped to the branch nearest `psi_prev`, so that yaw is continuous as in Eq. 1),
// velocity, and the Euler angles' exact rates from the body rates.
State state_from_rigid(const RigidState& r, double psi_prev);

// Body-to-world rotation matrix of a unit quaternion (w, x, y, z).
Eigen::Matrix3d rotation_of(const Eigen::Vector4d& q);

}  // namespace quadbench
