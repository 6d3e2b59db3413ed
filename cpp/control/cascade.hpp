// PX4's multicopter controller structure, beyond the paper's five laws: position P ->
// velocity PID -> thrust vector (tilt limit, thrust floor) -> attitude P on the quaternion
// error with roll and pitch ahead of yaw (MC_YAW_WEIGHT) -> body-rate PID (K P, K I, K D,
// the derivative on the measured rate through a low-pass) -> U1 and the torques.
// Parameters carry PX4's names and ranges. The exact law, as implemented, is in
// docs/model.md ("cascade").
#pragma once

#include <Eigen/Core>
#include <vector>

#include "control/cascade_consts.hpp"
#include "control/controller.hpp"

namespace quadbench {

class CascadeController final : public Controller {
 public:
  // The gains vector's order is cascade::Gain (control/cascade_consts.hpp, shared with the
  // batched kernel's lane).

  // The fixed constants (control/cascade_consts.hpp, shared with the batched kernel's lane).
  static constexpr double kAlphaRollPitch = cascade::kAlphaRollPitch;
  static constexpr double kAlphaYaw = cascade::kAlphaYaw;
  static constexpr double kVelDerivCutoffHz = cascade::kVelDerivCutoffHz;
  static constexpr double kRateIntLimit = cascade::kRateIntLimit;
  static constexpr double kRateIFactorRate = cascade::kRateIFactorRate;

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
