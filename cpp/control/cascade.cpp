#include "control/cascade.hpp"

#include <algorithm>
#include <array>
#include <cmath>

#include "control/filter.hpp"
#include "control/so3.hpp"
#include "model/kmath.hpp"

namespace quadbench {

namespace {

using cascade::kTwoPi;

// Unit quaternions (Hamilton, scalar first), every product summed in one written order so
// that a batched kernel can repeat it lane by lane.
struct Quat {
  double w, x, y, z;
};

Quat mul(const Quat& a, const Quat& b) {
  return {
      a.w * b.w - a.x * b.x - a.y * b.y - a.z * b.z, a.w * b.x + a.x * b.w + a.y * b.z - a.z * b.y,
      a.w * b.y - a.x * b.z + a.y * b.w + a.z * b.x, a.w * b.z + a.x * b.y - a.y * b.x + a.z * b.w};
}

Quat conj(const Quat& q) { return {q.w, -q.x, -q.y, -q.z}; }

// The scalar part made non-negative (q and -q are the same rotation).
Quat canonical(const Quat& q) { return q.w < 0.0 ? Quat{-q.w, -q.x, -q.y, -q.z} : q; }

// Rz(psi) Ry(theta) Rx(phi) as a quaternion, the plant's ZYX convention.
Quat from_euler(double phi, double theta, double psi) {
  double sp, cp, st, ct, sy, cy;
  kmath::sincos2(0.5 * phi, 0.5 * theta, sp, cp, st, ct);
  kmath::sincos(0.5 * psi, sy, cy);
  return {cy * ct * cp + sy * st * sp, cy * ct * sp - sy * st * cp, cy * st * cp + sy * ct * sp,
          sy * ct * cp - cy * st * sp};
}

// The shortest rotation taking unit vector u onto unit vector v (world frame).
Quat shortest_arc(const double u[3], const double v[3]) {
  const Quat q{1.0 + (u[0] * v[0] + u[1] * v[1] + u[2] * v[2]), u[1] * v[2] - u[2] * v[1],
               u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]};
  const double n = std::sqrt(q.w * q.w + q.x * q.x + q.y * q.y + q.z * q.z);
  return {q.w / n, q.x / n, q.y / n, q.z / n};
}

class CascadeRun final : public ControlRun {
 public:
  CascadeRun(const CascadeController& c, const ControlContext& ctx)
      : c_(c), ctx_(ctx), tan_tilt_(std::tan(ctx.outer.tilt_limit)) {
    const double N_vel = kTwoPi * CascadeController::kVelDerivCutoffHz;
    const double N_rate = kTwoPi * c.dgyro_cutoff;
    for (int i = 0; i < 3; ++i) {
      dvel_[i] = FilteredDerivative(N_vel, ctx.dt);
      drate_[i] = FilteredDerivative(N_rate, ctx.dt);
    }
    const QuadParams& p = ctx.params;
    torque_scale_ = {p.Jxx * CascadeController::kAlphaRollPitch,
                     p.Jyy * CascadeController::kAlphaRollPitch,
                     p.Jzz * CascadeController::kAlphaYaw};
    // PX4 divides the yaw gain by the weight, so that a small yaw error sees MC_YAW_P.
    yaw_gain_ = c.yaw_weight > cascade::kYawWeightMin ? c.att_p[2] / c.yaw_weight : c.att_p[2];
  }

  ControlOutput step(const ControlInput& in) override {
    const State& s = in.state;
    const ReferenceSample& r = in.ref;
    const AngleTrig& t = in.trig;
    const double g = ctx_.params.g, dt = ctx_.dt;

    // Position P and velocity PID (PX4's PositionControl): the acceleration setpoint,
    // with the reference's velocity and acceleration fed forward and the derivative on
    // the measured velocity (low-passed at MPC_VELD_LP).
    double e_v[3], a[3];
    for (int i = 0; i < 3; ++i) {
      const double vel_sp = r.vel[i] + c_.pos_p[i] * (r.pos[i] - s[i]);
      e_v[i] = vel_sp - s[6 + i];
      const double dvel = dvel_[i].update(s[6 + i]);
      a[i] = r.acc[i] + c_.vel_p[i] * e_v[i] + vel_int_[i] - c_.vel_d[i] * dvel;
    }

    // Thrust vector (PX4's _accelerationControl): the body z axis from (a_x, a_y, g), its
    // tilt limited to the cone of tilt_limit; the vertical part a_z + g floored; the
    // collective thrust gives that vertical part along the tilted axis.
    const double lift = a[2] + g;
    const bool at_floor = lift <= ctx_.outer.thrust_floor;
    const double lift_f = at_floor ? ctx_.outer.thrust_floor : lift;
    const double a_xy = std::sqrt(a[0] * a[0] + a[1] * a[1]);
    double ax = a[0], ay = a[1];
    if (a_xy > g * tan_tilt_) {
      const double f = g * tan_tilt_ / a_xy;
      ax *= f;
      ay *= f;
    }
    const double len = std::sqrt(ax * ax + ay * ay + g * g);
    const double b3d[3] = {ax / len, ay / len, g / len};
    ControlOutput out;
    out.U[0] = ctx_.params.m * (lift_f / b3d[2]);

    // Anti-windup (PX4's): no vertical integration further into the thrust floor; the
    // horizontal integrator tracks the tilt limit's cut (gain 2 / MPC_XY_VEL_P_ACC).
    const double arw = c_.vel_p[0] > 0.0 ? 2.0 / c_.vel_p[0] : 0.0;  // 0: open (tests only)
    const double e_int[3] = {e_v[0] - arw * (a[0] - ax), e_v[1] - arw * (a[1] - ay),
                             at_floor && e_v[2] <= 0.0 ? 0.0 : e_v[2]};
    for (int i = 0; i < 3; ++i) vel_int_[i] += c_.vel_i[i] * e_int[i] * dt;
    vel_int_[2] = std::clamp(vel_int_[2], -g, g);

    // Desired attitude: the reference's heading psi_d (ZYX yaw) with body z axis b3d, as
    // PX4's bodyzToAttitude builds it. With h = Rz(-psi_d) b3d = Ry(theta) Rx(phi) e3:
    double sps, cps;
    kmath::sincos(r.psi, sps, cps);
    const double h[3] = {cps * b3d[0] + sps * b3d[1], cps * b3d[1] - sps * b3d[0], b3d[2]};
    out.phi_d = kmath::atan2(-h[1], std::sqrt(h[0] * h[0] + h[2] * h[2]));
    out.theta_d = kmath::atan2(h[0], h[2]);
    const Quat qd = from_euler(out.phi_d, out.theta_d, r.psi);
    const Quat q = from_euler(s[3], s[4], s[5]);

    // Attitude P (PX4's AttitudeControl): the reduced attitude turns the thrust axis the
    // shortest way; only the fraction MC_YAW_WEIGHT of the remaining yaw is asked for.
    const double e_z[3] = {t.cpsi * t.sth * t.cphi + t.spsi * t.sphi,
                           t.spsi * t.sth * t.cphi - t.cpsi * t.sphi, t.cth * t.cphi};
    const Quat tilt = shortest_arc(e_z, b3d);
    const bool opposite =
        std::abs(tilt.x) > cascade::kOpposite || std::abs(tilt.y) > cascade::kOpposite;
    const Quat qd_red = opposite ? qd : mul(tilt, q);
    const Quat dyaw = canonical(mul(conj(qd_red), qd));
    // dyaw = (cos(h), 0, 0, sin(h)), |h| <= pi/2: PX4's cos(w acos(.)), sin(w asin(.)).
    double sy, cy;
    kmath::sincos(c_.yaw_weight * kmath::atan2(dyaw.z, dyaw.w), sy, cy);
    const Quat qe = canonical(mul(conj(q), mul(qd_red, Quat{cy, 0.0, 0.0, sy})));
    // Rate setpoint: P on 2 Im(qe), plus the reference's yaw rate about the world z axis
    // expressed in the body (R^T e3).
    const double rate_sp[3] = {c_.att_p[0] * 2.0 * qe.x - t.sth * r.dpsi,
                               c_.att_p[1] * 2.0 * qe.y + t.cth * t.sphi * r.dpsi,
                               yaw_gain_ * 2.0 * qe.z + t.cth * t.cphi * r.dpsi};

    // Body rates: Eq. 1's plant reads its Euler rates as body rates; on the rigid body
    // they are converted (a flight controller reads them from its gyro).
    double omega[3] = {s[9], s[10], s[11]};
    if (ctx_.rigid_body) {
      const Eigen::Vector3d b = so3::body_rates(t, s[9], s[10], s[11]);
      for (int i = 0; i < 3; ++i) omega[i] = b[i];
    }

    // Rate PID (PX4's RateControl, gains K P, K I, K D): the derivative on the measured
    // rate through the IMU_DGYRO_CUTOFF low-pass; the integral (forward Euler) weakened at
    // large errors and held within +-kRateIntLimit. Torque = J alpha u.
    for (int i = 0; i < 3; ++i) {
      const double e = rate_sp[i] - omega[i];
      const double domega = drate_[i].update(omega[i]);
      const double u =
          c_.rate_k[i] * c_.rate_p[i] * e + rate_int_[i] - c_.rate_k[i] * c_.rate_d[i] * domega;
      out.U[1 + i] = torque_scale_[i] * u;
      const double ef = e / CascadeController::kRateIFactorRate;
      const double i_factor = std::max(0.0, 1.0 - ef * ef);
      rate_int_[i] =
          std::clamp(rate_int_[i] + i_factor * c_.rate_k[i] * c_.rate_i[i] * e * dt,
                     -CascadeController::kRateIntLimit, CascadeController::kRateIntLimit);
    }
    return out;
  }

 private:
  const CascadeController& c_;
  const ControlContext ctx_;
  const double tan_tilt_;
  double yaw_gain_;
  std::array<double, 3> torque_scale_;
  std::array<FilteredDerivative, 3> dvel_, drate_;
  std::array<double, 3> vel_int_{0.0, 0.0, 0.0}, rate_int_{0.0, 0.0, 0.0};
};

}  // namespace

CascadeController::CascadeController(const std::vector<double>& g) {
  using namespace cascade;  // the gains' order
  pos_p = Eigen::Vector3d(g[kMpcXyP], g[kMpcXyP], g[kMpcZP]);
  vel_p = Eigen::Vector3d(g[kMpcXyVelP], g[kMpcXyVelP], g[kMpcZVelP]);
  vel_i = Eigen::Vector3d(g[kMpcXyVelI], g[kMpcXyVelI], g[kMpcZVelI]);
  vel_d = Eigen::Vector3d(g[kMpcXyVelD], g[kMpcXyVelD], g[kMpcZVelD]);
  att_p = Eigen::Vector3d(g[kMcRollP], g[kMcPitchP], g[kMcYawP]);
  yaw_weight = g[kMcYawWeight];
  for (int i = 0; i < 3; ++i) {
    rate_p[i] = g[kMcRollRateP + 4 * i];
    rate_i[i] = g[kMcRollRateP + 4 * i + 1];
    rate_d[i] = g[kMcRollRateP + 4 * i + 2];
    rate_k[i] = g[kMcRollRateP + 4 * i + 3];
  }
  dgyro_cutoff = g[kImuDgyroCutoff];
}

const ParamSpec& CascadeController::Spec() {
  // PX4's ranges (mc_pos_control's gain parameters, mc_att_control, mc_rate_control);
  // where PX4 states no maximum (the rate I gains, the pitch and yaw D gains) or a
  // range this loop cannot take (IMU_DGYRO_CUTOFF), the bound and its reason are in
  // docs/model.md.
  static const ParamSpec spec = [] {
    std::vector<std::string> names = {"MPC_XY_P",         "MPC_Z_P",          "MPC_XY_VEL_P_ACC",
                                      "MPC_XY_VEL_I_ACC", "MPC_XY_VEL_D_ACC", "MPC_Z_VEL_P_ACC",
                                      "MPC_Z_VEL_I_ACC",  "MPC_Z_VEL_D_ACC",  "MC_ROLL_P",
                                      "MC_PITCH_P",       "MC_YAW_P",         "MC_YAW_WEIGHT"};
    std::vector<double> lower = {0.0, 0.1, 1.2, 0.0, 0.1, 2.0, 0.2, 0.0, 0.0, 0.0, 0.0, 0.0};
    std::vector<double> upper = {2.0, 1.5, 5.0, 60.0, 2.0, 15.0, 3.0, 2.0, 12.0, 12.0, 5.0, 1.0};
    const char* axes[3] = {"ROLL", "PITCH", "YAW"};
    const double p_lower[3] = {0.01, 0.01, 0.0}, p_upper[3] = {0.5, 0.6, 0.6};
    for (int i = 0; i < 3; ++i) {
      const std::string a = std::string("MC_") + axes[i] + "RATE_";
      for (const char* sym : {"P", "I", "D", "K"}) names.push_back(a + sym);
      lower.insert(lower.end(), {p_lower[i], 0.0, 0.0, 0.01});
      upper.insert(upper.end(), {p_upper[i], 1.0, 0.01, 5.0});
    }
    names.push_back("IMU_DGYRO_CUTOFF");
    lower.push_back(1.0);
    upper.push_back(250.0);
    return spec_from_names("cascade", names, lower, upper);
  }();
  return spec;
}

std::unique_ptr<ControlRun> CascadeController::start(const ControlContext& ctx) const {
  return std::make_unique<CascadeRun>(*this, ctx);
}

}  // namespace quadbench
