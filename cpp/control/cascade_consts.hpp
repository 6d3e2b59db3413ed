// cascade's fixed constants and its gains' order (control/cascade.hpp), without Eigen: shared
// by the scalar law (control/cascade.cpp) and its lane in the batched kernel
// (batch/lanes/cascade.hpp), so that both engines fly the same doubles.
#pragma once

namespace quadbench::cascade {

// The gains vector's order (PX4's names), read by CascadeController and the lane.
enum Gain : int {
  kMpcXyP = 0,
  kMpcZP,
  kMpcXyVelP,
  kMpcXyVelI,
  kMpcXyVelD,
  kMpcZVelP,
  kMpcZVelI,
  kMpcZVelD,
  kMcRollP,
  kMcPitchP,
  kMcYawP,
  kMcYawWeight,
  kMcRollRateP,  // then I, D, K; pitch and yaw the same, 4 apart
  kMcPitchRateP = kMcRollRateP + 4,
  kMcYawRateP = kMcRollRateP + 8,
  kImuDgyroCutoff = kMcRollRateP + 12,
  kGains
};

constexpr double kTwoPi = 6.283185307179586;

// The angular acceleration (rad/s^2) that a unit normalised torque command gives on
// the reference airframe (PX4's x500, linearised at hover; docs/model.md): roll, pitch,
// yaw. The rate loop's output u (PX4's normalised torque) becomes J alpha u.
constexpr double kAlphaRollPitch = 250.0;
constexpr double kAlphaYaw = 17.6;
// Fixed at PX4's defaults (not parameters): the velocity derivative's low-pass
// (MPC_VELD_LP, Hz), the rate integrators' limit (MC_RR/PR/YR_INT_LIM, normalised
// torque) and the rate error at which the I term's factor reaches 0 (400 deg/s).
constexpr double kVelDerivCutoffHz = 5.0;
constexpr double kRateIntLimit = 0.3;
constexpr double kRateIFactorRate = 400.0 * 3.14159265358979323846 / 180.0;
// PX4 divides the yaw gain by the weight above this weight.
constexpr double kYawWeightMin = 1e-4;
// |x| or |y| of the tilt's shortest arc beyond this: the thrust axis points the other way.
constexpr double kOpposite = 1.0 - 1e-5;

}  // namespace quadbench::cascade
