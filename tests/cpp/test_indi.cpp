// indi, incremental nonlinear dynamic inversion (docs/model.md): its spec, hover as an
// equilibrium, the rejection of a torque the law does not know (against geo and the
// steady state both must reach), and the continuous inversion it approaches as its
// filter's corner grows.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <cstdio>
#include <string>

#include "control/indi.hpp"
#include "control/registry.hpp"
#include "model/mixing.hpp"
#include "model/plant_ext.hpp"
#include "model/rk4.hpp"
#include "sim/simulator.hpp"
#include "test_helpers.hpp"

namespace quadbench {
namespace {

using Eigen::Vector3d;

TEST(Indi, SpecHasFifteenPerAxisParametersInOrder) {
  const ParamSpec& spec = param_spec("indi");
  EXPECT_EQ(spec.names,
            (std::vector<std::string>{"x.kx", "x.kv", "y.kx", "y.kv", "z.kx", "z.kv", "phi.kR",
                                      "phi.kOmega", "phi.N", "theta.kR", "theta.kOmega", "theta.N",
                                      "psi.kR", "psi.kOmega", "psi.N"}));
  for (std::size_t i = 0; i < spec.size(); ++i) {
    const std::string sym = spec.names[i].substr(spec.names[i].find('.') + 1);
    const double lo = sym == "N" ? 10.0 : 0.0;
    const double hi = sym == "N" ? 100.0 : sym == "kx" || sym == "kR" ? 1e4 : 200.0;
    EXPECT_EQ(spec.lower[i], lo) << spec.names[i];
    EXPECT_EQ(spec.upper[i], hi) << spec.names[i];
  }
  EXPECT_EQ(spec.symbols, (std::vector<std::string>{"kx", "kv", "kR", "kOmega", "N"}));
  EXPECT_TRUE(controller_entry("indi").beyond_paper);
}

TEST(Indi, GainsAreReadInSpecOrder) {
  std::vector<double> g(15);
  for (std::size_t i = 0; i < g.size(); ++i) g[i] = 10.0 + i;
  const IndiController c(g);
  EXPECT_EIGEN_NEAR(c.kx, Vector3d(10, 12, 14), 0.0);
  EXPECT_EIGEN_NEAR(c.kv, Vector3d(11, 13, 15), 0.0);
  EXPECT_EIGEN_NEAR(c.kR, Vector3d(16, 19, 22), 0.0);
  EXPECT_EIGEN_NEAR(c.kOmega, Vector3d(17, 20, 23), 0.0);
  EXPECT_EIGEN_NEAR(c.N, Vector3d(18, 21, 24), 0.0);
}

// Hover at the reference, on the ideal plant and with rotor lag: nothing moves, the
// thrust is the weight and the torques are exactly zero (the rotors report equal
// speeds, so the filtered torque and the filtered angular acceleration are both 0).
TEST(Indi, HoverIsAnEquilibrium) {
  const auto ctrl = make_controller("indi", test::example_gains("indi"));
  Scenario lag = make_scenario("nominal");
  lag.extras.motor_tau = 0.03;
  for (const Scenario& sc : {make_scenario("nominal"), lag}) {
    SimConfig cfg;
    cfg.duration = 2.0;
    cfg.initial_state = State::Zero();
    cfg.initial_state[2] = 1.0;
    Recording rec;
    const SimSummary s = simulate(*ctrl, sc, cfg, HoverReference(Vector3d(0.0, 0.0, 1.0)), &rec);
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
}

// simulate()'s featured loop, written out (ideal sensors, no disturbance set, no rotor
// limit, rotor lag on Eq. 1's plant), with one thing it has no input for: a constant body
// torque tau_d (N m) added to the rotational equations - a centre of mass off the thrust
// axis, say - which neither the law nor its model knows of.
struct Flight {
  std::vector<double> t, state, command, inputs;  // per step: 1, 12, 2, 4 (U as commanded)
};

Flight fly_with_torque(const Controller& ctrl, const Scenario& sc, const SimConfig& cfg,
                       const Reference& ref, const Vector3d& tau_d) {
  const ControlContext ctx{
      cfg.params, cfg.outer,         cfg.dt, cfg.corner_scale, cfg.exact_position_rates,
      false,      sc.max_rotor_speed};
  auto run = ctrl.start(ctx);
  const QuadParams& p = sc.plant;
  ExtState xs;
  xs.head<12>() = cfg.initial_state;
  xs.tail<4>().setConstant(std::sqrt(sc.plant_mass * p.g / (4.0 * p.kt)));
  const double J[3] = {p.Jxx, p.Jyy, p.Jzz};
  Flight f;
  const long n = step_count(cfg);
  for (long k = 0; k < n; ++k) {
    const double t = static_cast<double>(k) * cfg.dt;
    const State s = xs.head<12>();
    const Eigen::Vector4d w = xs.tail<4>();
    const double wr = -w[0] + w[1] - w[2] + w[3];
    const ControlOutput u =
        run->step(ControlInput{t, s, AngleTrig::of(s), ref.at(t), wr, {w[0], w[1], w[2], w[3]}});
    const Rotors rot = rotors_for(p, u.U);
    ExtInput xin;
    xin.w_cmd = rot.w;
    const auto f_ext = [&](const ExtState& v) {
      ExtState d = ext_derivative(p, sc.plant_mass, sc.extras, v, xin);
      for (int i = 0; i < 3; ++i)
        if (tau_d[i] != 0.0) d[9 + i] += tau_d[i] / J[i];
      return d;
    };
    f.t.push_back(t);
    f.state.insert(f.state.end(), s.data(), s.data() + 12);
    f.command.insert(f.command.end(), {u.phi_d, u.theta_d});
    f.inputs.insert(f.inputs.end(), u.U.data(), u.U.data() + 4);
    xs = rk4_step(f_ext, xs, cfg.dt);
  }
  return f;
}

Scenario lagged(double motor_tau) {
  Scenario sc = make_scenario("nominal");
  sc.extras.motor_tau = motor_tau;
  return sc;
}

SimConfig hover_config(double duration) {
  SimConfig cfg;
  cfg.duration = duration;
  cfg.initial_state = State::Zero();
  cfg.initial_state[2] = 1.0;
  return cfg;
}

// Without the torque, the written-out loop is simulate()'s, bit for bit: what the next
// test measures is the law, not a different harness.
TEST(Indi, TorqueHarnessWithoutTorqueIsTheSimulatorsLoop) {
  const auto ctrl = make_controller("indi", test::example_gains("indi"));
  const Scenario sc = lagged(0.03);
  SimConfig cfg = hover_config(2.0);
  cfg.initial_state.head<6>() << 0.3, -0.2, 1.4, 0.1, -0.05, 0.2;
  const HoverReference ref(Vector3d(0.0, 0.0, 1.0));
  Recording rec;
  ASSERT_EQ(simulate(*ctrl, sc, cfg, ref, &rec).status, Status::kOk);
  const Flight f = fly_with_torque(*ctrl, sc, cfg, ref, Vector3d::Zero());
  ASSERT_EQ(f.state.size(), rec.state.size());
  EXPECT_EQ(f.state, rec.state);
  EXPECT_EQ(f.command, rec.command);
}

// Mean of column c (of `width`) over the steps with t >= t0.
double tail_mean(const Flight& f, const std::vector<double>& v, int width, int c, double t0) {
  double sum = 0.0;
  int count = 0;
  for (std::size_t k = 0; k < f.t.size(); ++k)
    if (f.t[k] >= t0) {
      sum += v[width * k + c];
      ++count;
    }
  return sum / count;
}

// 1/2 vee(Rd^T R - R^T Rd) for R = Rz Ry Rx of (phi, theta, psi) and Rd of (phi_d, theta_d, 0).
Vector3d attitude_error(double phi, double theta, double psi, double phi_d, double theta_d) {
  const auto zyx = [](double a, double b, double c) {
    return (Eigen::AngleAxisd(c, Vector3d::UnitZ()) * Eigen::AngleAxisd(b, Vector3d::UnitY()) *
            Eigen::AngleAxisd(a, Vector3d::UnitX()))
        .toRotationMatrix();
  };
  const Eigen::Matrix3d R = zyx(phi, theta, psi), Rd = zyx(phi_d, theta_d, 0.0);
  const Eigen::Matrix3d A = Rd.transpose() * R - R.transpose() * Rd;
  return 0.5 * Vector3d(A(2, 1), A(0, 2), A(1, 0));
}

// (a) Hover with rotor lag (30 ms) under an unknown constant torque. geo, whose torque
// is its model's J nu + Omega x J Omega, must let its attitude error grow until its
// stiffness carries the torque: at rest, J kR e_R = tau_d, e_R = 1/2 vee(Rd^T R - R^T Rd)
// (about phi_d - phi = -tau_x / (Jxx kR) per axis), whatever kOmega and the position loop
// do. indi, with the same gains and no integral term, reads the torque in the angular
// acceleration the rotors do not explain and must settle with no attitude error (and no
// position error).
TEST(Indi, RejectsAnUnknownTorqueUnderRotorLagWhereGeoKeepsAnOffset) {
  const std::vector<double> gi = test::example_gains("indi");
  // geo with the same gains: indi's but psi.N (geo takes psi's rates from the reference).
  const std::vector<double> gg(gi.begin(), gi.begin() + 14);
  const Vector3d tau_d(0.05, -0.03, 0.01);  // N m: the weight about 1 mm off the roll axis
  const Scenario sc = lagged(0.03);
  const SimConfig cfg = hover_config(10.0);
  const HoverReference ref(Vector3d(0.0, 0.0, 1.0));
  const Flight fi = fly_with_torque(*make_controller("indi", gi), sc, cfg, ref, tau_d);
  const Flight fg = fly_with_torque(*make_controller("geo", gg), sc, cfg, ref, tau_d);
  ASSERT_EQ(fi.t.size(), 10000u);

  const QuadParams p;
  const double kR = gi[6];
  const Vector3d J(p.Jxx, p.Jyy, p.Jzz);
  const double t0 = 8.0;  // both have settled (attitude in < 0.5 s, position in ~ 2 s)
  for (const Flight* f : {&fi, &fg})
    for (std::size_t k = 0; k < f->t.size(); ++k)
      if (f->t[k] >= t0) {
        ASSERT_LT(std::abs(f->state[12 * k + 9]) + std::abs(f->state[12 * k + 10]) +
                      std::abs(f->state[12 * k + 11]),
                  1e-6)
            << (f == &fi ? "indi" : "geo") << " not at rest at t = " << f->t[k];
      }
  // Steady means: the attitude errors as the ITSE counts them, e_R and the position error.
  struct Steady {
    Vector3d e, e_R, pos;
  };
  const auto steady = [&](const Flight& f) {
    Steady st;
    const double phi = tail_mean(f, f.state, 12, 3, t0), theta = tail_mean(f, f.state, 12, 4, t0);
    const double psi = tail_mean(f, f.state, 12, 5, t0);
    const double phi_d = tail_mean(f, f.command, 2, 0, t0);
    const double theta_d = tail_mean(f, f.command, 2, 1, t0);
    st.e = Vector3d(phi_d - phi, theta_d - theta, -psi);  // psi_d = 0
    st.e_R = attitude_error(phi, theta, psi, phi_d, theta_d);
    for (int i = 0; i < 3; ++i) st.pos[i] = tail_mean(f, f.state, 12, i, t0) - ref.at(0.0).pos[i];
    return st;
  };
  const Steady geo = steady(fg), indi = steady(fi);
  const Vector3d predicted = tau_d.cwiseQuotient(J) / kR;
  std::printf(
      "steady e_R: geo %.4g %.4g %.4g (tau_d / (J kR): %.4g %.4g %.4g), indi %.3g %.3g "
      "%.3g\nsteady attitude error (rad): geo %.4g %.4g %.4g, indi %.3g %.3g %.3g\n"
      "steady position error (m): geo %.3g %.3g %.3g, indi %.3g %.3g %.3g\n",
      geo.e_R[0], geo.e_R[1], geo.e_R[2], predicted[0], predicted[1], predicted[2], indi.e_R[0],
      indi.e_R[1], indi.e_R[2], geo.e[0], geo.e[1], geo.e[2], indi.e[0], indi.e[1], indi.e[2],
      geo.pos[0], geo.pos[1], geo.pos[2], indi.pos[0], indi.pos[1], indi.pos[2]);
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(geo.e_R[i], predicted[i], 0.01 * std::abs(predicted[i])) << "axis " << i;
    // The angles' errors agree with e_R to second order in the small angles (yaw's picks
    // up about phi_d theta_d / 2 from the tilted command).
    EXPECT_NEAR(geo.e[i], -predicted[i],
                0.02 * std::abs(predicted[i]) + std::abs(predicted[0] * predicted[1]))
        << "axis " << i;
    EXPECT_LT(std::abs(indi.e[i]), 1e-6 * std::abs(geo.e[i])) << "axis " << i;
  }
  EXPECT_GT(geo.pos.head<2>().norm(), 0.01);  // geo's position loop holds the tilt offset
  EXPECT_LT(indi.pos.norm(), 1e-6);
  RecordProperty("geo_steady_attitude_error", std::to_string(geo.e.norm()));
  RecordProperty("indi_steady_attitude_error", std::to_string(indi.e.norm()));
}

// (b) On the ideal plant (no lag, the law's model is the plant), INDI approximates the
// dynamic inversion tau = J nu + Omega x J Omega + (Jr Wr dtheta, -Jr Wr dphi, 0) (geo's
// torque) without knowing its last two terms, m(t): it measures them in the angular
// acceleration the rotors do not explain, through its low-pass (whose delay at low
// frequency is sqrt(2)/N) and a backward difference of the rates (the mean over the last
// step: dt/2 more). So its torque must trail the continuous law, computed here from the
// recorded state at each step, by about (sqrt(2)/N + dt/2) |dm/dt|, and approach it as
// the corner N grows. Position feedback off (kx = kv = 0): the commanded attitude is
// level, Rd = I and Omega_d = 0, so nu = -kR e_R - kOmega Omega with e_R = 1/2 vee(R - R^T);
// the vehicle starts tilted and spinning, so m is a sizeable part of the torque.
struct InversionError {
  double worst = 0.0;      // max |torque - continuous law| (N m), t >= 0.1 s
  double predicted = 0.0;  // (sqrt(2)/N + dt/2) max |dm/dt| over the same steps
  double peak = 0.0;       // max |m|
};

InversionError inversion_error(double N) {
  const double kR = 100.0, kOmega = 10.0;
  std::vector<double> g = {0, 0, 0, 0, 0, 0, kR, kOmega, N, kR, kOmega, N, kR, kOmega, N};
  const IndiController ctrl(g);  // N beyond the spec's 100 rad/s: built directly
  SimConfig cfg = hover_config(1.0);
  cfg.initial_state.segment<3>(3) << 0.3, -0.2, 0.1;
  cfg.initial_state.tail<3>() << 2.0, -3.0, 4.0;
  Recording rec;
  const SimSummary s =
      simulate(ctrl, make_scenario("nominal"), cfg, HoverReference(Vector3d(0.0, 0.0, 1.0)), &rec);
  EXPECT_EQ(s.status, Status::kOk) << s.reason;
  const QuadParams p;
  const Vector3d J(p.Jxx, p.Jyy, p.Jzz);
  InversionError out;
  double rate = 0.0;
  Vector3d m_prev = Vector3d::Zero();
  for (std::size_t k = 1; k < rec.t.size(); ++k) {
    const double* x = rec.state.data() + 12 * k;
    for (int i = 0; i < 4; ++i) EXPECT_GT(rec.rotor[4 * k + i], 0.0);  // no rotor clipped
    const Eigen::Matrix3d R =
        (Eigen::AngleAxisd(x[5], Vector3d::UnitZ()) * Eigen::AngleAxisd(x[4], Vector3d::UnitY()) *
         Eigen::AngleAxisd(x[3], Vector3d::UnitX()))
            .toRotationMatrix();
    const Eigen::Matrix3d A = R - R.transpose();
    const Vector3d e_R = 0.5 * Vector3d(A(2, 1), A(0, 2), A(1, 0));
    const Vector3d Omega(x[9], x[10], x[11]);
    const Vector3d nu = -kR * e_R - kOmega * Omega;
    const double* w = rec.rotor.data() + 4 * (k - 1);  // Wr of the previous step
    const double Wr = -w[0] + w[1] - w[2] + w[3];
    const Vector3d m = Omega.cross(J.cwiseProduct(Omega)) +
                       Vector3d(p.Jr * Wr * Omega[1], -p.Jr * Wr * Omega[0], 0.0);
    const Vector3d truth = J.cwiseProduct(nu) + m;
    const Vector3d indi(rec.inputs[4 * k + 1], rec.inputs[4 * k + 2], rec.inputs[4 * k + 3]);
    out.peak = std::max(out.peak, m.cwiseAbs().maxCoeff());
    if (rec.t[k] >= 0.1) {  // past the filters' start (each starts at rest at its first sample)
      out.worst = std::max(out.worst, (indi - truth).cwiseAbs().maxCoeff());
      rate = std::max(rate, (m - m_prev).cwiseAbs().maxCoeff() / cfg.dt);
    }
    m_prev = m;
  }
  out.predicted = (std::sqrt(2.0) / N + 0.5 * cfg.dt) * rate;
  return out;
}

TEST(Indi, ApproachesTheContinuousInversionAsItsCornerGrows) {
  double last = 0.0;
  for (double N : {100.0, 300.0, 1000.0}) {
    const InversionError e = inversion_error(N);
    std::printf(
        "N = %g rad/s: max |torque - continuous inversion| %.3g N m (lag estimate %.3g), "
        "peak of the terms indi does not model %.3g N m\n",
        N, e.worst, e.predicted, e.peak);
    EXPECT_GT(e.peak, 0.02);
    EXPECT_GT(e.worst, 0.8 * e.predicted) << "N = " << N;
    EXPECT_LT(e.worst, 1.4 * e.predicted) << "N = " << N;
    if (last > 0.0) EXPECT_LT(e.worst, 0.5 * last) << "N = " << N;
    last = e.worst;
    RecordProperty("error_N" + std::to_string(static_cast<int>(N)), std::to_string(e.worst));
  }
}

// On the rigid body with rotor lag the law takes the body rates (as a gyro reads them) and
// flies the spiral as geo does with the same gains (geo differs only in its model of the
// coupling and gyroscopic terms, which indi measures instead). Read as body rates, the
// Euler rates would make the increment's angular acceleration the wrong one.
TEST(Indi, FliesTheSpiralOnTheRigidBodyWithRotorLagAsGeoDoes) {
  const std::vector<double> gi = test::example_gains("indi");
  const std::vector<double> gg(gi.begin(), gi.begin() + 14);
  Scenario sc = lagged(0.03);
  sc.extras.rigid_body = true;
  const SimSummary si = simulate(*make_controller("indi", gi), sc, SimConfig(), SpiralReference());
  const SimSummary sg = simulate(*make_controller("geo", gg), sc, SimConfig(), SpiralReference());
  ASSERT_EQ(si.status, Status::kOk) << si.reason;
  ASSERT_EQ(sg.status, Status::kOk) << sg.reason;
  std::printf("rigid body, rotor lag 30 ms: ITSE indi %.5g, geo %.5g\n", si.itse, sg.itse);
  EXPECT_NEAR(si.itse, sg.itse, 0.02 * sg.itse);
}

}  // namespace
}  // namespace quadbench
