// lqr, the error-state LQR (docs/model.md): its spec and weights, the hover model against
// the plant's own derivative, the exact discretisation against Eigen's matrix exponential
// and the plant's RK4 step, the DARE's solution (residual, symmetric positive definite,
// stable closed loop, a scalar case by hand, its errors), and small steps from hover flown
// in the simulator against the linear closed loop x_k+1 = (A - B K) x_k.
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <cmath>
#include <cstdio>
#include <functional>
#include <string>
#include <unsupported/Eigen/MatrixFunctions>

#include "control/error_model.hpp"
#include "control/lqr.hpp"
#include "control/registry.hpp"
#include "control/riccati.hpp"
#include "model/rk4.hpp"
#include "sim/simulator.hpp"
#include "test_helpers.hpp"

namespace quadbench {
namespace {

namespace em = error_model;
using Eigen::MatrixXd;

double max_abs(const MatrixXd& M) { return M.cwiseAbs().maxCoeff(); }

TEST(Lqr, SpecIsElevenLog10WeightsInMinusFourToSix) {
  const ParamSpec& spec = param_spec("lqr");
  EXPECT_EQ(spec.names, (std::vector<std::string>{
                            "log10_Q.pos_xy", "log10_Q.pos_z", "log10_Q.vel_xy", "log10_Q.vel_z",
                            "log10_Q.att_rp", "log10_Q.att_yaw", "log10_Q.rate_rp",
                            "log10_Q.rate_yaw", "log10_R.thrust", "log10_R.torque_rp",
                            "log10_R.torque_yaw"}));
  for (std::size_t i = 0; i < spec.size(); ++i) {
    EXPECT_EQ(spec.lower[i], -4.0) << spec.names[i];
    EXPECT_EQ(spec.upper[i], 6.0) << spec.names[i];
  }
  EXPECT_TRUE(spec.axis_symbols.empty());  // free names, not "axis.symbol"
  EXPECT_TRUE(controller_entry("lqr").beyond_paper);
}

TEST(Lqr, WeightsAreTenToTheGainsOnTheirStates) {
  std::vector<double> g(em::kWeights);
  for (int i = 0; i < em::kWeights; ++i) g[i] = 0.1 * (i + 1);
  const em::Weights w = em::weights_from_log10(g);
  const int group[12] = {em::kQPosXY,  em::kQPosXY,  em::kQPosZ,  em::kQAttRP,
                         em::kQAttRP,  em::kQAttYaw, em::kQVelXY, em::kQVelXY,
                         em::kQVelZ,   em::kQRateRP, em::kQRateRP, em::kQRateYaw};
  for (int i = 0; i < 12; ++i)
    for (int j = 0; j < 12; ++j)
      EXPECT_EQ(w.Q(i, j), i == j ? std::pow(10.0, g[group[i]]) : 0.0) << i << ", " << j;
  const int input[4] = {em::kRThrust, em::kRTorqueRP, em::kRTorqueRP, em::kRTorqueYaw};
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 4; ++j)
      EXPECT_EQ(w.R(i, j), i == j ? std::pow(10.0, g[input[i]]) : 0.0) << i << ", " << j;
  g.pop_back();
  EXPECT_THROW(em::weights_from_log10(g), std::invalid_argument);
}

// The plant's Jacobian at hover with heading psi0, by central differences of
// plant_derivative (plant.hpp), in the heading frame: the continuous model's A and B.
TEST(Lqr, HoverModelIsThePlantsJacobianInTheHeadingFrame) {
  const QuadParams p;
  const em::LinearModel c = em::continuous_model(p);
  for (double psi0 : {0.0, 0.7, -2.5}) {
    State s0 = State::Zero();
    s0[5] = psi0;
    PlantInput u0;
    u0.U[0] = p.m * p.g;
    const double eps = 1e-6;
    MatrixXd J(12, 12), Ju(12, 4);
    for (int j = 0; j < 12; ++j) {
      State sp = s0, sm = s0;
      sp[j] += eps;
      sm[j] -= eps;
      J.col(j) = (plant_derivative(p, p.m, sp, u0) - plant_derivative(p, p.m, sm, u0)) / (2 * eps);
    }
    for (int j = 0; j < 4; ++j) {
      PlantInput up = u0, um = u0;
      up.U[j] += eps;
      um.U[j] -= eps;
      Ju.col(j) = (plant_derivative(p, p.m, s0, up) - plant_derivative(p, p.m, s0, um)) / (2 * eps);
    }
    // T maps world errors into the heading frame: Rz(-psi0) on position and velocity.
    MatrixXd T = MatrixXd::Identity(12, 12);
    for (int b : {0, 6}) {
      T(b, b) = T(b + 1, b + 1) = std::cos(psi0);
      T(b, b + 1) = std::sin(psi0);
      T(b + 1, b) = -std::sin(psi0);
    }
    EXPECT_LT(max_abs(T * J * T.transpose() - c.A), 1e-8) << "psi0 = " << psi0;
    EXPECT_LT(max_abs(T * Ju - c.B), 1e-8) << "psi0 = " << psi0;
  }
}

// Van Loan: exp([[A, B], [0, 0]] h) = [[A_d, B_d], [0, I]], by Eigen's Pade approximant with
// scaling and squaring, which knows nothing of nilpotency.
TEST(Lqr, DiscretisationIsTheMatrixExponential) {
  const QuadParams p;
  for (double h : {0.001, 0.01, 0.3}) {
    const em::LinearModel c = em::continuous_model(p);
    const em::LinearModel d = em::discretise(c, h);
    MatrixXd M = MatrixXd::Zero(16, 16);
    M.topLeftCorner(12, 12) = c.A * h;
    M.topRightCorner(12, 4) = c.B * h;
    const MatrixXd E = M.exp();
    EXPECT_LT(max_abs(E.topLeftCorner(12, 12) - d.A), 1e-14 * max_abs(d.A)) << "h = " << h;
    EXPECT_LT(max_abs(E.topRightCorner(12, 4) - d.B), 1e-13 * max_abs(d.B)) << "h = " << h;
  }
  EXPECT_THROW(em::discretise(em::continuous_model(p), 0.0), std::invalid_argument);
  em::LinearModel bad = em::continuous_model(p);
  bad.A(0, 0) = -1.0;  // not nilpotent: the series would not end
  EXPECT_THROW(em::discretise(bad, 0.001), std::invalid_argument);
}

// The plant's own RK4 step (the simulator's integrator) from hover, differentiated by central
// differences: A_d and B_d to O(eps^2) plus the plant's curvature.
TEST(Lqr, DiscretisationIsThePlantsStepLinearised) {
  const QuadParams p;
  const double dt = 0.001, eps = 1e-6;
  const em::LinearModel d = em::discretise(em::continuous_model(p), dt);
  State s0 = State::Zero();
  s0[2] = 1.0;
  PlantInput u0;
  u0.U[0] = p.m * p.g;
  auto step = [&](const State& s, const PlantInput& in) {
    return rk4_step([&](const State& x) { return plant_derivative(p, p.m, x, in); }, s, dt);
  };
  MatrixXd Ad(12, 12), Bd(12, 4);
  for (int j = 0; j < 12; ++j) {
    State sp = s0, sm = s0;
    sp[j] += eps;
    sm[j] -= eps;
    Ad.col(j) = (step(sp, u0) - step(sm, u0)) / (2 * eps);
  }
  for (int j = 0; j < 4; ++j) {
    PlantInput up = u0, um = u0;
    up.U[j] += eps;
    um.U[j] -= eps;
    Bd.col(j) = (step(s0, up) - step(s0, um)) / (2 * eps);
  }
  EXPECT_LT(max_abs(Ad - d.A), 1e-9);
  EXPECT_LT(max_abs(Bd - d.B), 1e-9 * max_abs(d.B));
}

// Weight vectors: the example, the bounds' corners that stress the solver, and a middle one.
std::vector<std::vector<double>> weight_cases() {
  return {test::example_gains("lqr"),
          std::vector<double>(11, 1.0),
          {6, 6, 6, 6, 6, 6, 6, 6, -4, -4, -4},  // stiffest: W_k badly conditioned
          {-4, -4, -4, -4, -4, -4, -4, -4, 6, 6, 6},  // slowest: rho = 1 - 1e-6
          {6, 6, -4, -4, -4, -4, -4, -4, 6, 6, 6},
          {-4, -4, -4, -4, 6, 6, -4, -4, -4, -4, -4}};
}

TEST(Lqr, DareSolutionIsSymmetricPositiveDefiniteAndStabilising) {
  for (const auto& g : weight_cases()) {
    const LqrDesign d = lqr_design(g, QuadParams(), 0.001);
    const MatrixXd A = d.model.A, B = d.model.B, Q = d.weights.Q, R = d.weights.R, P = d.P;
    // The residual, recomputed here in its textbook form.
    const MatrixXd F = A.transpose() * P * A -
                       A.transpose() * P * B * (R + B.transpose() * P * B).inverse() *
                           B.transpose() * P * A +
                       Q - P;
    EXPECT_LT(max_abs(F) / max_abs(P), 1e-13) << ::testing::PrintToString(g);
    EXPECT_LT(d.residual, 1e-13);
    EXPECT_EQ(max_abs(P - P.transpose()), 0.0);
    const Eigen::SelfAdjointEigenSolver<MatrixXd> pe(P);
    EXPECT_GT(pe.eigenvalues().minCoeff(), 0.0);
    const MatrixXd K = (R + B.transpose() * P * B).ldlt().solve(B.transpose() * P * A);
    EXPECT_LT(max_abs(K - MatrixXd(d.K)), 1e-10 * max_abs(K));
    const Eigen::VectorXcd ev = Eigen::EigenSolver<MatrixXd>(A - B * K).eigenvalues();
    const double rho = ev.cwiseAbs().maxCoeff();
    EXPECT_LT(rho, 1.0) << ::testing::PrintToString(g);
    EXPECT_NEAR(rho, d.spectral_radius, 1e-12);
    std::printf("weights %s: %d doubling steps, residual %.2g, spectral radius 1 - %.3g\n",
                ::testing::PrintToString(g).c_str(), d.iterations, d.residual, 1.0 - rho);
  }
}

// The optimal cost decreases with R and increases with Q, and P is the cost of the LQR run:
// sum over k of x_k^T (Q + K^T R K) x_k along x_k+1 = (A - B K) x_k equals x_0^T P x_0.
TEST(Lqr, PIsTheClosedLoopsCost) {
  const LqrDesign d = lqr_design(test::example_gains("lqr"), QuadParams(), 0.001);
  const MatrixXd Acl = d.model.A - d.model.B * d.K;
  const MatrixXd W = d.weights.Q + d.K.transpose() * d.weights.R * d.K;
  Eigen::VectorXd x = Eigen::VectorXd::Zero(12);
  x[0] = 0.05;
  x[4] = 0.02;
  x[11] = 0.1;
  const double expected = x.dot(d.P * x);
  double cost = 0.0;
  for (int k = 0; k < 200000; ++k) {
    cost += x.dot(W * x);
    x = Acl * x;
  }
  EXPECT_NEAR(cost, expected, 1e-10 * expected);
}

// The scalar DARE p = a^2 p - a^2 b^2 p^2 / (r + b^2 p) + q, i.e.
// b^2 p^2 + (r (1 - a^2) - q b^2) p - q r = 0, by the quadratic formula.
TEST(Riccati, ScalarCaseMatchesTheQuadraticFormula) {
  for (double a : {0.5, 1.0, 2.0}) {
    const double b = 0.3, q = 2.0, r = 0.7;
    const double bb = b * b, c1 = r * (1 - a * a) - q * bb;
    const double p = (-c1 + std::sqrt(c1 * c1 + 4 * bb * q * r)) / (2 * bb);
    const DareSolution s = solve_dare(MatrixXd::Constant(1, 1, a), MatrixXd::Constant(1, 1, b),
                                      MatrixXd::Constant(1, 1, q), MatrixXd::Constant(1, 1, r));
    EXPECT_NEAR(s.P(0, 0), p, 1e-13 * p) << "a = " << a;
    EXPECT_NEAR(s.K(0, 0), b * p * a / (r + bb * p), 1e-13) << "a = " << a;
    EXPECT_LT(s.spectral_radius, 1.0);
  }
}

void expect_throw_with(const std::function<void()>& f, const std::string& text) {
  try {
    f();
    ADD_FAILURE() << "no exception, expected one saying '" << text << "'";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find(text), std::string::npos) << e.what();
  }
}

TEST(Riccati, RefusesWhatItCannotSolve) {
  // An unstable mode (1.5) that the input cannot move.
  MatrixXd A(2, 2), B(2, 1);
  A << 1.5, 0.0, 0.0, 0.5;
  B << 0.0, 1.0;
  const MatrixXd Q = MatrixXd::Identity(2, 2), R = MatrixXd::Identity(1, 1);
  expect_throw_with([&] { solve_dare(A, B, Q, R); }, "not stabilisable");
  // The same mode in reach of the input, but too few doubling steps allowed.
  B << 1.0, 1.0;
  DareOptions few;
  few.max_iterations = 1;
  expect_throw_with([&] { solve_dare(A, B, Q, R, few); }, "did not converge");
  EXPECT_NO_THROW(solve_dare(A, B, Q, R));
  expect_throw_with([&] { solve_dare(A, B, Q, -R); }, "R is not positive definite");
  expect_throw_with([&] { solve_dare(A, B, -Q, R); }, "Q is not positive semi-definite");
  MatrixXd Qa = Q;
  Qa(0, 1) = 0.5;
  expect_throw_with([&] { solve_dare(A, B, Qa, R); }, "Q is not symmetric");
  expect_throw_with([&] { solve_dare(A, B.transpose(), Q, R); }, "B must have");
  expect_throw_with(
      [&] { solve_dare(A * std::nan(""), B, Q, R); }, "must be finite");
  // A law's bad step.
  expect_throw_with([&] { lqr_design(test::example_gains("lqr"), QuadParams(), -0.001); },
                    "must be positive");
}

TEST(Lqr, HoverIsAnEquilibrium) {
  const auto ctrl = make_controller("lqr", test::example_gains("lqr"));
  SimConfig cfg;
  cfg.duration = 1.0;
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
    ASSERT_EQ(rec.command[2 * k], 0.0);
    ASSERT_EQ(rec.command[2 * k + 1], 0.0);
  }
}

// Flies a small step from hover (the reference at (0, 0, 1), heading 0, so that the error
// state is s - s_ref) and returns the largest |x_sim - x_lin| over the run, x_lin from
// x_k+1 = (A - B K) x_k with the design for cfg.dt.
double step_deviation(const State& offset, const Scenario& sc, double dt) {
  const std::vector<double> g = test::example_gains("lqr");
  const auto ctrl = make_controller("lqr", g);
  SimConfig cfg;
  cfg.duration = 4.0;
  cfg.dt = dt;
  State ref = State::Zero();
  ref[2] = 1.0;
  cfg.initial_state = ref + offset;
  Recording rec;
  const SimSummary s =
      simulate(*ctrl, sc, cfg, HoverReference(Eigen::Vector3d(0.0, 0.0, 1.0)), &rec);
  EXPECT_EQ(s.status, Status::kOk) << s.reason;
  const LqrDesign d = lqr_design(g, QuadParams(), dt);
  const em::StateMatrix Acl = d.model.A - d.model.B * d.K;
  em::ErrorState x = offset;
  double dev = 0.0;
  for (std::size_t k = 0; k < rec.t.size(); ++k) {
    const Eigen::Map<const State> sk(rec.state.data() + 12 * k);
    dev = std::max(dev, (sk - ref - x).cwiseAbs().maxCoeff());
    x = Acl * x;
  }
  const Eigen::Map<const State> last(rec.state.data() + 12 * (rec.t.size() - 1));
  EXPECT_LT((last - ref).cwiseAbs().maxCoeff(), 0.05 * offset.cwiseAbs().maxCoeff());
  return dev;
}

// What separates the two is the plant's nonlinearity only (RK4 integrates the linear model
// exactly: its solutions over a step are polynomials of degree 4), so the deviation is of
// second order in the step: it falls by 4 when the step halves, and stays below 2 % of it
// (0.9 % for the roll step: mostly g (1 - cos phi), which the hover model does not have).
TEST(Lqr, SmallStepsFromHoverFollowTheLinearClosedLoop) {
  Scenario rigid = make_scenario("nominal");
  rigid.extras.rigid_body = true;
  struct Step {
    const char* name;
    int index;
    double size;
  };
  for (const Step& st : {Step{"5 cm in x", 0, 0.05}, Step{"5 cm in z", 2, 0.05},
                         Step{"0.05 rad of roll", 3, 0.05}, Step{"0.05 rad of yaw", 5, 0.05}}) {
    for (const auto& [plant, sc] : {std::pair<const char*, Scenario>{"paper", make_scenario(
                                                                                  "nominal")},
                                    {"rigid body", rigid}}) {
      for (double dt : {0.001, 0.002}) {
        State offset = State::Zero();
        offset[st.index] = st.size;
        const double full = step_deviation(offset, sc, dt);
        const double half = step_deviation(0.5 * offset, sc, dt);
        std::printf("%s, %s plant, dt %g: max |x - x_lin| %.3g (half the step: %.3g)\n", st.name,
                    plant, dt, full, half);
        EXPECT_LT(full, 0.02 * st.size) << st.name << ", " << plant << ", dt " << dt;
        if (full > 1e-12) {  // the z and yaw steps stay linear: nothing to scale
          EXPECT_GT(full / half, 3.5) << st.name << ", " << plant << ", dt " << dt;
          EXPECT_LT(full / half, 4.5) << st.name << ", " << plant << ", dt " << dt;
        }
      }
    }
  }
}

// Another step than the design's 1 ms: start() designs anew (the linear-step test above flies
// dt = 2 ms against its own design), and the controller's own design is the nominal one.
TEST(Lqr, ControllerHoldsTheNominalDesign) {
  const auto made = make_controller("lqr", test::example_gains("lqr"));
  const auto& c = dynamic_cast<const LqrController&>(*made);
  const LqrDesign d = lqr_design(test::example_gains("lqr"), QuadParams(), 0.001);
  EXPECT_EQ(c.design().dt, 0.001);
  EXPECT_EQ(MatrixXd(c.design().K), MatrixXd(d.K));
}

}  // namespace
}  // namespace quadbench
