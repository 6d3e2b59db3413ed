// geo, the geometric tracking law on SE(3) (docs/model.md): its spec, a hover
// equilibrium, and a small tilt step against the linearised closed loop.
#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "control/geo.hpp"
#include "control/registry.hpp"
#include "sim/simulator.hpp"
#include "test_helpers.hpp"

namespace quadbench {
namespace {

TEST(Geo, SpecHasFourteenPerAxisParametersInOrder) {
  const ParamSpec& spec = param_spec("geo");
  EXPECT_EQ(spec.names,
            (std::vector<std::string>{"x.kx", "x.kv", "y.kx", "y.kv", "z.kx", "z.kv", "phi.kR",
                                      "phi.kOmega", "phi.N", "theta.kR", "theta.kOmega",
                                      "theta.N", "psi.kR", "psi.kOmega"}));
  for (std::size_t i = 0; i < spec.size(); ++i) {
    const std::string sym = spec.names[i].substr(spec.names[i].find('.') + 1);
    const double lo = sym == "N" ? 10.0 : 0.0;
    const double hi = sym == "N" ? 100.0 : sym == "kx" || sym == "kR" ? 1e4 : 200.0;
    EXPECT_EQ(spec.lower[i], lo) << spec.names[i];
    EXPECT_EQ(spec.upper[i], hi) << spec.names[i];
  }
  EXPECT_EQ(spec.symbols, (std::vector<std::string>{"kx", "kv", "kR", "kOmega", "N"}));
  EXPECT_TRUE(controller_entry("geo").beyond_paper);
}

TEST(Geo, GainsAreReadInSpecOrder) {
  std::vector<double> g(14);
  for (std::size_t i = 0; i < g.size(); ++i) g[i] = 10.0 + i;
  const GeoController c(g);
  EXPECT_EIGEN_NEAR(c.kx, Eigen::Vector3d(10, 12, 14), 0.0);
  EXPECT_EIGEN_NEAR(c.kv, Eigen::Vector3d(11, 13, 15), 0.0);
  EXPECT_EIGEN_NEAR(c.kR, Eigen::Vector3d(16, 19, 22), 0.0);
  EXPECT_EIGEN_NEAR(c.kOmega, Eigen::Vector3d(17, 20, 23), 0.0);
  EXPECT_EIGEN_NEAR(c.N, Eigen::Vector2d(18, 21), 0.0);
}

TEST(Geo, HoverIsAnEquilibrium) {
  const auto ctrl = make_controller("geo", test::example_gains("geo"));
  SimConfig cfg;
  cfg.duration = 2.0;
  cfg.initial_state = State::Zero();
  cfg.initial_state[2] = 1.0;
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

// From hover with a small roll, with no position feedback (kx = kv = 0, so the
// desired attitude is level and Omega_d = 0 exactly), the roll axis is
// phi'' = -kR sin(phi) - kOmega phi' after the law cancels the plant's coupling:
// linearised, e'' + kOmega e' + kR e = 0.
TEST(Geo, SmallTiltStepDecaysAsTheLinearisationPredicts) {
  const double kR = 400.0, kOmega = 16.0, phi0 = 0.05;  // wn = 20 rad/s, zeta = 0.4
  std::vector<double> g = {0, 0, 0, 0, 0, 0, kR, kOmega, 100, kR, kOmega, 100, kR, kOmega};
  const auto ctrl = make_controller("geo", g);
  SimConfig cfg;
  cfg.duration = 1.0;
  cfg.initial_state = State::Zero();
  cfg.initial_state[2] = 1.0;
  cfg.initial_state[3] = phi0;
  Recording rec;
  const SimSummary s = simulate(*ctrl, make_scenario("nominal"), cfg,
                                HoverReference(Eigen::Vector3d(0.0, 0.0, 1.0)), &rec);
  ASSERT_EQ(s.status, Status::kOk) << s.reason;

  const double wn = std::sqrt(kR), zeta = kOmega / (2.0 * wn);
  const double wd = wn * std::sqrt(1.0 - zeta * zeta);
  // The sampled-data truth: the torque is computed at t_k and held over the step, so
  // the linearised roll is a double integrator driven by a held input, which a step
  // of dt integrates exactly.
  double x = phi0, v = 0.0;
  double err_analytic = 0.0, err_sampled = 0.0, err_other = 0.0;
  for (std::size_t k = 0; k < rec.t.size(); ++k) {
    const double t = rec.t[k], phi = rec.state[12 * k + 3];
    const double analytic =
        phi0 * std::exp(-zeta * wn * t) * (std::cos(wd * t) + zeta * wn / wd * std::sin(wd * t));
    err_analytic = std::max(err_analytic, std::abs(phi - analytic));
    err_sampled = std::max(err_sampled, std::abs(phi - x));
    err_other = std::max({err_other, std::abs(rec.state[12 * k + 4]),
                          std::abs(rec.state[12 * k + 5])});
    EXPECT_EQ(rec.command[2 * k], 0.0);  // level commanded attitude
    const double u = -kR * x - kOmega * v;
    x += cfg.dt * v + 0.5 * cfg.dt * cfg.dt * u;
    v += cfg.dt * u;
  }
  // Against the sampled linear loop, what remains is sin(phi) vs phi: a relative
  // torque error below phi0^2 / 6 = 4.2e-4, i.e. about 2e-5 rad of response.
  EXPECT_LT(err_sampled, 5e-5);
  // Against the continuous analytic response, the zero-order hold adds its half-step
  // delay: about |phi'|max dt / 2 = phi0 wn dt / 2 = 5e-4 rad, growing with the
  // slightly reduced damping over the decay; 1e-3 rad (2 % of phi0) bounds both.
  EXPECT_LT(err_analytic, 1e-3);
  // Pitch and yaw stay at rest up to the one-step lag in the gyroscopic cancellation.
  EXPECT_LT(err_other, 1e-6);
  RecordProperty("max_error_vs_analytic", std::to_string(err_analytic));
  RecordProperty("max_error_vs_sampled", std::to_string(err_sampled));
  std::printf("tilt step: max |phi - analytic| %.3g rad, max |phi - sampled| %.3g rad\n",
              err_analytic, err_sampled);
}

}  // namespace
}  // namespace quadbench
