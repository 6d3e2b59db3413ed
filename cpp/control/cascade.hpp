// PX4's multicopter controller structure, beyond the paper's five laws: position P ->
// velocity PID -> thrust vector (tilt limit, thrust floor) -> attitude P on the quaternion
// error with roll and pitch ahead of yaw (MC_YAW_WEIGHT) -> body-rate PID (K P, K I, K D,
// the derivative on the measured rate through a low-pass) -> U1 and the torques.
// Parameters carry PX4's names and ranges. The exact law, as implemented, is in
// docs/model.md ("cascade").
#pragma once

#include <Eigen/Core>
#include <vector>

#include "control/controller.hpp"

namespace quadbench {

class CascadeController final : public Controller {
 public:
  // The parameters in the gains vector's order (PX4's names).
  enum Param : int {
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
    kParams
  };

  // The angular acceleration (rad/s^2) that a unit normalised torque command gives on
  // the reference airframe (PX4's x500, linearised at hover; docs/model.md): roll, pitch,
  // yaw. The rate loop's output u (PX4's normalised torque) becomes J alpha u.
  static constexpr double kAlphaRollPitch = 250.0;
  static constexpr double kAlphaYaw = 17.6;
  // Fixed at PX4's defaults (not parameters): the velocity derivative's low-pass
  // (MPC_VELD_LP, Hz), the rate integrators' limit (MC_RR/PR/YR_INT_LIM, normalised
  // torque) and the rate error at which the I term's factor reaches 0 (400 deg/s).
  static constexpr double kVelDerivCutoffHz = 5.0;
  static constexpr double kRateIntLimit = 0.3;
  static constexpr double kRateIFactorRate = 400.0 * 3.14159265358979323846 / 180.0;

  explicit CascadeController(const std::vector<double>& gains);
  static const ParamSpec& Spec();
  const ParamSpec& spec() const override { return Spec(); }
  std::unique_ptr<ControlRun> start(const ControlContext& ctx) const override;

  Eigen::Vector3d pos_p;                           // MPC_XY_P, MPC_XY_P, MPC_Z_P (1/s)
  Eigen::Vector3d vel_p, vel_i, vel_d;             // MPC_{XY,Z}_VEL_{P,I,D}_ACC, x, y, z
  Eigen::Vector3d att_p;                           // MC_ROLL_P, MC_PITCH_P, MC_YAW_P (1/s)
  double yaw_weight = 0.0;                         // MC_YAW_WEIGHT
  Eigen::Vector3d rate_p, rate_i, rate_d, rate_k;  // MC_{ROLL,PITCH,YAW}RATE_{P,I,D,K}
  double dgyro_cutoff = 0.0;                       // IMU_DGYRO_CUTOFF (Hz)
};

}  // namespace quadbench
