// cascade, PX4's cascaded controller (docs/model.md): its spec, a hover equilibrium, each
// loop's step response against its linear closed loop on hover, and the yaw weight.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <utility>
#include <vector>

#include "control/cascade.hpp"
#include "control/registry.hpp"
#include "sim/simulator.hpp"
#include "test_helpers.hpp"

namespace quadbench {
namespace {

TEST(Cascade, SpecHasPx4NamesAndRanges) {
  const ParamSpec& spec = param_spec("cascade");
  const std::vector<std::string> names = {
      "MPC_XY_P",         "MPC_Z_P",         "MPC_XY_VEL_P_ACC", "MPC_XY_VEL_I_ACC",
      "MPC_XY_VEL_D_ACC", "MPC_Z_VEL_P_ACC", "MPC_Z_VEL_I_ACC",  "MPC_Z_VEL_D_ACC",
      "MC_ROLL_P",        "MC_PITCH_P",      "MC_YAW_P",         "MC_YAW_WEIGHT",
      "MC_ROLLRATE_P",    "MC_ROLLRATE_I",   "MC_ROLLRATE_D",    "MC_ROLLRATE_K",
      "MC_PITCHRATE_P",   "MC_PITCHRATE_I",  "MC_PITCHRATE_D",   "MC_PITCHRATE_K",
      "MC_YAWRATE_P",     "MC_YAWRATE_I",    "MC_YAWRATE_D",     "MC_YAWRATE_K",
      "IMU_DGYRO_CUTOFF"};
  EXPECT_EQ(spec.names, names);
  EXPECT_EQ(spec.size(), static_cast<std::size_t>(cascade::kGains));
  // PX4's parameter definitions; the bounds PX4 leaves open are docs/model.md's.
  const std::vector<double> lower = {0.0, 0.1,  1.2, 0.0,  0.1, 2.0,  0.2,  0.0,  0.0,
                                     0.0, 0.0,  0.0, 0.01, 0.0, 0.0,  0.01, 0.01, 0.0,
                                     0.0, 0.01, 0.0, 0.0,  0.0, 0.01, 1.0};
  const std::vector<double> upper = {2.0,  1.5, 5.0, 60.0, 2.0,  15.0, 3.0,  2.0, 12.0,
                                     12.0, 5.0, 1.0, 0.5,  1.0,  0.01, 5.0,  0.6, 1.0,
                                     0.01, 5.0, 0.6, 1.0,  0.01, 5.0,  250.0};
  EXPECT_EQ(spec.lower, lower);
  EXPECT_EQ(spec.upper, upper);
  EXPECT_TRUE(spec.axis_symbols.empty());  // free names, not "axis.symbol"
  EXPECT_TRUE(controller_entry("cascade").beyond_paper);
  EXPECT_EQ(controller_entry("cascade").description,
            "PX4's cascaded P/PID (position, velocity, attitude, rate)");
}

// The example gains with some replaced by name; the controller is built directly, so that a
// test may set a gain outside PX4's range (0 to open an outer loop).
CascadeController with_gains(const std::vector<std::pair<std::string, double>>& set) {
  const ParamSpec& spec = param_spec("cascade");
  std::vector<double> g = test::example_gains("cascade");
  for (const auto& [name, value] : set) {
    const auto at = std::find(spec.names.begin(), spec.names.end(), name);
    EXPECT_NE(at, spec.names.end()) << name;
    if (at != spec.names.end()) g[at - spec.names.begin()] = value;
  }
  return CascadeController(g);
}

const std::vector<std::pair<std::string, double>> kNoHorizontalLoop = {{"MPC_XY_P", 0.0},
                                                                       {"MPC_XY_VEL_P_ACC", 0.0},
                                                                       {"MPC_XY_VEL_I_ACC", 0.0},
                                                                       {"MPC_XY_VEL_D_ACC", 0.0}};

SimConfig hover_config(double duration) {
  SimConfig cfg;
  cfg.duration = duration;
  cfg.initial_state = State::Zero();
  cfg.initial_state[2] = 1.0;
  return cfg;
}

TEST(Cascade, HoverIsAnEquilibrium) {
  const auto ctrl = make_controller("cascade", test::example_gains("cascade"));
  const SimConfig cfg = hover_config(2.0);
  Recording rec;
  const SimSummary s = simulate(*ctrl, make_scenario("nominal"), cfg,
                                HoverReference(Eigen::Vector3d(0.0, 0.0, 1.0)), &rec);
  ASSERT_EQ(s.status, Status::kOk) << s.reason;
  const QuadParams p;
  for (std::size_t k = 0; k < rec.t.size(); ++k) {
    const Eigen::Map<const State> x(rec.state.data() + 12 * k);
    ASSERT_LT((x - cfg.initial_state).cwiseAbs().maxCoeff(), 1e-12) << "t = " << rec.t[k];
    ASSERT_NEAR(rec.inputs[4 * k], p.m * p.g, 1e-12);
    for (int i = 1; i < 4; ++i) ASSERT_EQ(rec.inputs[4 * k + i], 0.0);
  }
  EXPECT_LT(s.itse, 1e-20);
}

// One axis of the attitude and rate loops, linearised about hover (docs/model.md):
//   phi' = w,  w' = alpha u,  u = K P (w_sp - w) + I - K D d,  w_sp = -P_att phi,
//   I' = K I_gain (w_sp - w),  d = N (w - f), f' = N (w - f)  (N s / (s + N) on w).
struct AxisLoop {
  double alpha, p_att, K, P, I, D, N;
};

// The continuous closed loop from (phi0, w0), RK4 at a step far below the loop's time
// scales; returns w (or phi) at the times 0, dt, 2 dt, ...
std::vector<double> continuous_response(const AxisLoop& l, double phi0, double w0, double dt,
                                        std::size_t n, bool angle) {
  using V = Eigen::Vector4d;  // phi, w, I, f
  const auto f = [&](const V& x) {
    const double w_sp = -l.p_att * x[0], e = w_sp - x[1];
    const double u = l.K * l.P * e + x[2] - l.K * l.D * l.N * (x[1] - x[3]);
    return V(x[1], l.alpha * u, l.K * l.I * e, l.N * (x[1] - x[3]));
  };
  V x(phi0, w0, 0.0, w0);  // the filter starts at rest on w0
  const int sub = 100;
  const double h = dt / sub;
  std::vector<double> out;
  for (std::size_t k = 0; k < n; ++k) {
    out.push_back(angle ? x[0] : x[1]);
    for (int j = 0; j < sub; ++j) {
      const V k1 = f(x), k2 = f(x + 0.5 * h * k1), k3 = f(x + 0.5 * h * k2), k4 = f(x + h * k3);
      x += h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
    }
  }
  return out;
}

// The same loop sampled as the engine runs it: u computed at t_k and held over the step
// (so w and phi integrate it exactly), the derivative through the Tustin filter started at
// rest, the integral by forward Euler.
std::vector<double> sampled_response(const AxisLoop& l, double phi0, double w0, double dt,
                                     std::size_t n, bool angle) {
  const double c1 = 2.0 * l.N / (2.0 + l.N * dt), c2 = (2.0 - l.N * dt) / (2.0 + l.N * dt);
  double phi = phi0, w = w0, I = 0.0, d = 0.0, w_prev = w0;
  std::vector<double> out;
  for (std::size_t k = 0; k < n; ++k) {
    out.push_back(angle ? phi : w);
    if (k > 0) d = c1 * (w - w_prev) + c2 * d;
    w_prev = w;
    const double e = -l.p_att * 2.0 * std::sin(0.5 * phi) - w;  // 2 Im(qe) of a pure roll
    const double u = l.K * l.P * e + I - l.K * l.D * d;
    I += l.K * l.I * e * dt;
    phi += dt * w + 0.5 * dt * dt * l.alpha * u;
    w += dt * l.alpha * u;
  }
  return out;
}

struct Deviation {
  double continuous = 0.0, sampled = 0.0;
};

// Flies the roll loop from (phi0, w0) at hover with the given rate gains and roll P, the
// other outer loops open, and compares the recorded roll rate (or roll) with both truths.
Deviation roll_response(const AxisLoop& l, double phi0, double w0, bool angle) {
  auto set = kNoHorizontalLoop;
  set.insert(set.end(), {{"MC_ROLL_P", l.p_att},
                         {"MC_PITCH_P", 0.0},
                         {"MC_YAW_P", 0.0},
                         {"MC_ROLLRATE_K", l.K},
                         {"MC_ROLLRATE_P", l.P},
                         {"MC_ROLLRATE_I", l.I},
                         {"MC_ROLLRATE_D", l.D},
                         {"IMU_DGYRO_CUTOFF", l.N / (2.0 * 3.14159265358979323846)}});
  const CascadeController ctrl = with_gains(set);
  SimConfig cfg = hover_config(1.0);
  cfg.initial_state[3] = phi0;
  cfg.initial_state[9] = w0;
  Recording rec;
  const SimSummary s = simulate(ctrl, make_scenario("nominal"), cfg,
                                HoverReference(Eigen::Vector3d(0.0, 0.0, 1.0)), &rec);
  EXPECT_EQ(s.status, Status::kOk) << s.reason;
  const std::size_t n = rec.t.size();
  const auto cont = continuous_response(l, phi0, w0, cfg.dt, n, angle);
  const auto samp = sampled_response(l, phi0, w0, cfg.dt, n, angle);
  Deviation dev;
  for (std::size_t k = 0; k < n; ++k) {
    const double v = rec.state[12 * k + (angle ? 3 : 9)];
    dev.continuous = std::max(dev.continuous, std::abs(v - cont[k]));
    dev.sampled = std::max(dev.sampled, std::abs(v - samp[k]));
  }
  return dev;
}

// A small roll-rate step (the rate at 0.05 rad/s, its setpoint 0: roll P, pitch and yaw
// P and the horizontal loops at 0): PX4's default rate gains, and K = 2 with others (K
// multiplies P, I and D).
TEST(Cascade, RateLoopStepFollowsItsLinearClosedLoop) {
  const double w0 = 0.05, N30 = 2.0 * 3.14159265358979323846 * 30.0;
  for (const AxisLoop& l : {AxisLoop{250.0, 0.0, 1.0, 0.15, 0.2, 0.003, N30},
                            AxisLoop{250.0, 0.0, 2.0, 0.1, 0.4, 0.002, 2.0 * N30}}) {
    const Deviation dev = roll_response(l, 0.0, w0, false);
    // Against the sampled loop: only the integral's i_factor (1 - (e / 400 deg/s)^2,
    // 5e-5 here) and the rotors' gyroscopic coupling to pitch differ.
    EXPECT_LT(dev.sampled, 1e-4 * w0) << "K = " << l.K;
    // Against the continuous loop: the zero-order hold's half-step delay at the loop's
    // crossover (about 20 rad/s: 1 % of the step).
    EXPECT_LT(dev.continuous, 0.02 * w0) << "K = " << l.K;
    std::printf("rate step, K = %g: max |w - continuous| %.3g, max |w - sampled| %.3g rad/s\n", l.K,
                dev.continuous, dev.sampled);
  }
}

// A small roll step (0.05 rad) through attitude P and the rate loop (the horizontal loops
// open, so the commanded attitude stays level).
TEST(Cascade, AttitudeStepFollowsItsLinearClosedLoop) {
  const double phi0 = 0.05, N30 = 2.0 * 3.14159265358979323846 * 30.0;
  for (const AxisLoop& l : {AxisLoop{250.0, 4.0, 1.0, 0.15, 0.2, 0.003, N30},
                            AxisLoop{250.0, 12.0, 1.0, 0.15, 0.2, 0.003, N30}}) {
    const Deviation dev = roll_response(l, phi0, 0.0, true);
    // The sampled loop takes 2 sin(phi/2) as the law; what remains is the i_factor (up to
    // (12 * 0.05 / 6.98)^2 = 0.7 % off the small I term) and the gyroscopic coupling.
    EXPECT_LT(dev.sampled, 2e-4 * phi0) << "MC_ROLL_P = " << l.p_att;
    // The continuous loop: the hold's delay and 2 sin(phi/2) vs phi (phi0^2 / 24).
    EXPECT_LT(dev.continuous, 0.02 * phi0) << "MC_ROLL_P = " << l.p_att;
    std::printf("roll step, MC_ROLL_P = %g: max |phi - continuous| %.3g, sampled %.3g rad\n",
                l.p_att, dev.continuous, dev.sampled);
  }
}

// A climb-rate step: the reference climbs at 0.2 m/s from the hover point, MPC_Z_P = 0 so
// the velocity setpoint is the reference's. Level, the vertical acceleration is exactly the
// velocity loop's a_z: v' = P (v_r - v) + I - D d, I' = I_gain (v_r - v), d the derivative
// of v through N s / (s + N) at MPC_VELD_LP = 5 Hz.
class Climb final : public Reference {
 public:
  explicit Climb(double v) : v_(v) {}
  ReferenceSample at(double t) const override {
    ReferenceSample r;
    r.pos = Eigen::Vector3d(0.0, 0.0, 1.0 + v_ * t);
    r.vel = Eigen::Vector3d(0.0, 0.0, v_);
    r.acc.setZero();
    return r;
  }

 private:
  double v_;
};

TEST(Cascade, VerticalVelocityStepFollowsItsLinearClosedLoop) {
  const double vr = 0.2, P = 4.0, I = 2.0, D = 0.3;
  const double N = 2.0 * 3.14159265358979323846 * CascadeController::kVelDerivCutoffHz;
  const CascadeController ctrl = with_gains(
      {{"MPC_Z_P", 0.0}, {"MPC_Z_VEL_P_ACC", P}, {"MPC_Z_VEL_I_ACC", I}, {"MPC_Z_VEL_D_ACC", D}});
  const SimConfig cfg = hover_config(8.0);
  Recording rec;
  const SimSummary s = simulate(ctrl, make_scenario("nominal"), cfg, Climb(vr), &rec);
  ASSERT_EQ(s.status, Status::kOk) << s.reason;

  // Continuous truth: x = (v, I, f), RK4 at dt / 100.
  using V = Eigen::Vector3d;
  const auto f = [&](const V& x) {
    const double e = vr - x[0];
    return V(P * e + x[1] - D * N * (x[0] - x[2]), I * e, N * (x[0] - x[2]));
  };
  V x = V::Zero();
  // Sampled truth: a held over the step, the Tustin filter, forward Euler integral.
  const double c1 = 2.0 * N / (2.0 + N * cfg.dt), c2 = (2.0 - N * cfg.dt) / (2.0 + N * cfg.dt);
  double v = 0.0, Is = 0.0, d = 0.0, v_prev = 0.0;
  double err_c = 0.0, err_s = 0.0, level = 0.0;
  const double h = cfg.dt / 100.0;
  for (std::size_t k = 0; k < rec.t.size(); ++k) {
    const double vz = rec.state[12 * k + 8];
    err_c = std::max(err_c, std::abs(vz - x[0]));
    err_s = std::max(err_s, std::abs(vz - v));
    for (int i : {3, 4, 9, 10}) level = std::max(level, std::abs(rec.state[12 * k + i]));
    for (int j = 0; j < 100; ++j) {
      const V k1 = f(x), k2 = f(x + 0.5 * h * k1), k3 = f(x + 0.5 * h * k2), k4 = f(x + h * k3);
      x += h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
    }
    if (k > 0) d = c1 * (v - v_prev) + c2 * d;
    v_prev = v;
    const double a = P * (vr - v) + Is - D * d;
    Is += I * (vr - v) * cfg.dt;
    v += cfg.dt * a;
  }
  EXPECT_EQ(level, 0.0);        // nothing tilts it
  EXPECT_LT(err_s, 1e-12);      // the sampled loop is the law, exactly
  EXPECT_LT(err_c, 0.01 * vr);  // the hold's half step at a few rad/s
  EXPECT_NEAR(rec.state[12 * (rec.t.size() - 1) + 8], vr, 0.01 * vr);  // settled
  std::printf("climb step: max |vz - continuous| %.3g, max |vz - sampled| %.3g m/s\n", err_c,
              err_s);
}

// The yaw weight (PX4's MC_YAW_WEIGHT): from a large roll and yaw error together (0.6 and
// 1.2 rad, the horizontal loops open), the times at which the thrust axis' tilt and the yaw
// first fall below 10 % of their initial values. With equal_loops the yaw rate loop is
// given roll's linear dynamics (K P alpha, K I alpha, K D alpha) and MC_YAW_P = MC_ROLL_P,
// so that only the weight tells the axes apart; otherwise yaw keeps PX4's default gains.
struct Settle {
  double tilt = -1.0, yaw = -1.0;
};

Settle settle_times(double yaw_weight, bool equal_loops) {
  const double a_rp = CascadeController::kAlphaRollPitch, a_y = CascadeController::kAlphaYaw;
  const double Ky = 5.0;  // the yaw rate gains need K to reach roll's K P alpha
  auto set = kNoHorizontalLoop;
  set.insert(set.end(), {{"MC_ROLL_P", 4.0}, {"MC_PITCH_P", 4.0}, {"MC_YAW_WEIGHT", yaw_weight}});
  if (equal_loops)
    set.insert(set.end(), {{"MC_YAW_P", 4.0},
                           {"MC_YAWRATE_K", Ky},
                           {"MC_YAWRATE_P", 0.15 * a_rp / (Ky * a_y)},
                           {"MC_YAWRATE_I", 0.2 * a_rp / (Ky * a_y)},
                           {"MC_YAWRATE_D", 0.003 * a_rp / (Ky * a_y)}});
  const CascadeController ctrl = with_gains(set);
  const double phi0 = 0.6, psi0 = 1.2;
  SimConfig cfg = hover_config(8.0);
  cfg.initial_state[3] = phi0;
  cfg.initial_state[5] = psi0;
  Recording rec;
  const SimSummary s = simulate(ctrl, make_scenario("nominal"), cfg,
                                HoverReference(Eigen::Vector3d(0.0, 0.0, 1.0)), &rec);
  EXPECT_EQ(s.status, Status::kOk) << s.reason;
  Settle out;
  for (std::size_t k = 0; k < rec.t.size(); ++k) {
    const double phi = rec.state[12 * k + 3], theta = rec.state[12 * k + 4];
    const double tilt = std::acos(std::cos(phi) * std::cos(theta));  // the thrust axis' angle
    const double yaw = std::abs(rec.state[12 * k + 5]);
    if (out.tilt < 0.0 && tilt < 0.1 * phi0) out.tilt = rec.t[k];
    if (out.yaw < 0.0 && yaw < 0.1 * psi0) out.yaw = rec.t[k];
  }
  return out;
}

TEST(Cascade, YawWeightPutsRollAndPitchAheadOfYaw) {
  for (bool equal : {true, false}) {
    const Settle w04 = settle_times(0.4, equal), w1 = settle_times(1.0, equal);
    std::printf(
        "%s yaw loop: weight 0.4: tilt settles at %.3f s, yaw at %.3f s; "
        "weight 1: tilt %.3f s, yaw %.3f s\n",
        equal ? "roll's" : "PX4's", w04.tilt, w04.yaw, w1.tilt, w1.yaw);
    ASSERT_GT(w04.tilt, 0.0);
    ASSERT_GT(w04.yaw, 0.0);
    ASSERT_GT(w1.tilt, 0.0);
    ASSERT_GT(w1.yaw, 0.0);
    // Yaw deprioritised: the tilt (roll) converges before yaw, and sooner than at full
    // weight, where the shortest rotation to the full attitude mixes yaw into it.
    EXPECT_LT(w04.tilt, w04.yaw) << "equal loops " << equal;
    EXPECT_LT(w04.tilt, 0.95 * w1.tilt) << "equal loops " << equal;
    // The yaw error itself decays as at full weight (PX4 divides MC_YAW_P by the weight:
    // "this ratio has no impact on the yaw gain").
    EXPECT_NEAR(w04.yaw, w1.yaw, 0.05 * w1.yaw) << "equal loops " << equal;
  }
}

// On the rigid body the law converts the state's Euler rates to body rates (as a gyro
// reads them): the example gains fly the spiral there too, close to Eq. 1's plant.
TEST(Cascade, FliesTheSpiralOnTheRigidBody) {
  const auto ctrl = make_controller("cascade", test::example_gains("cascade"));
  Scenario rigid = make_scenario("nominal");
  rigid.extras.rigid_body = true;
  const SimSummary r = simulate(*ctrl, rigid, SimConfig(), SpiralReference());
  const SimSummary p = simulate(*ctrl, make_scenario("nominal"), SimConfig(), SpiralReference());
  ASSERT_EQ(r.status, Status::kOk) << r.reason;
  EXPECT_LT(r.itse, 1.0);
  EXPECT_NEAR(r.itse, p.itse, 0.2 * p.itse);
  std::printf("spiral ITSE: rigid body %.4f, Eq. 1's plant %.4f\n", r.itse, p.itse);
}

}  // namespace
}  // namespace quadbench
