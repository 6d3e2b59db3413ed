// mpc, the constrained linear MPC (docs/model.md): its spec (lqr's), the exact split into four
// subsystems, the unconstrained first input against the 100 Hz infinite-horizon LQR of the
// same weights, the rotors' input bounds on every commanded input and the tilt limit on the
// commanded attitude along demanding flights, and the sample-and-hold between solves.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "control/error_model.hpp"
#include "control/lqr.hpp"
#include "control/mpc.hpp"
#include "control/registry.hpp"
#include "sim/simulator.hpp"
#include "sim/trajectory.hpp"
#include "test_helpers.hpp"

namespace quadbench {
namespace {

namespace em = error_model;
constexpr double kInf = std::numeric_limits<double>::infinity();

// A law whose every control step's output (and the time) is kept.
class Recorded final : public Controller {
 public:
  explicit Recorded(const Controller& inner) : inner_(inner) {}
  const ParamSpec& spec() const override { return inner_.spec(); }
  std::unique_ptr<ControlRun> start(const ControlContext& ctx) const override {
    ctx_ = ctx;
    return std::make_unique<Run>(inner_.start(ctx), const_cast<Recorded*>(this));
  }
  mutable ControlContext ctx_;
  std::vector<ControlOutput> out;
  std::vector<double> t;

 private:
  struct Run final : ControlRun {
    Run(std::unique_ptr<ControlRun> r, Recorded* o) : inner(std::move(r)), owner(o) {}
    ControlOutput step(const ControlInput& in) override {
      const ControlOutput o = inner->step(in);
      owner->out.push_back(o);
      owner->t.push_back(in.t);
      return o;
    }
    std::unique_ptr<ControlRun> inner;
    Recorded* owner;
  };
  const Controller& inner_;
};

TEST(Mpc, SpecIsTheLqrsAndTheRegistryLineIsBeyondThePaper) {
  const ParamSpec& spec = param_spec("mpc");
  const ParamSpec& lqr = param_spec("lqr");
  EXPECT_EQ(spec.names, lqr.names);
  EXPECT_EQ(spec.lower, lqr.lower);
  EXPECT_EQ(spec.upper, lqr.upper);
  EXPECT_TRUE(controller_entry("mpc").beyond_paper);
  EXPECT_NE(controller_entry("mpc").description.find("MPC"), std::string::npos);
}

TEST(Mpc, DesignIsAt100HzWithTheDaresTerminalCostAndFourSubsystems) {
  const MpcController c(test::example_gains("mpc"));
  const MpcDesign& d = c.design();
  EXPECT_EQ(d.hold, 10);
  EXPECT_DOUBLE_EQ(d.h, 0.01);
  const LqrDesign l = lqr_design(test::example_gains("mpc"), QuadParams(), 0.01);
  EXPECT_LE((d.P - l.P).cwiseAbs().maxCoeff(), 1e-12 * l.P.cwiseAbs().maxCoeff());
  int states = 0;
  for (const MpcSubsystem& s : d.sub) {
    states += static_cast<int>(s.states.size());
    EXPECT_EQ(s.H.rows(), MpcController::kHorizon);
    EXPECT_EQ(s.qp.n(), MpcController::kHorizon);
    EXPECT_EQ(s.qp.m(), (s.attitude >= 0 ? 2 : 1) * MpcController::kHorizon);
    // P's block is the subsystem's own DARE solution: nothing couples it to the others.
    for (int i : s.states)
      for (int j = 0; j < em::kStates; ++j)
        if (std::find(s.states.begin(), s.states.end(), j) == s.states.end())
          EXPECT_LE(std::abs(d.P(i, j)), 1e-9 * d.P.cwiseAbs().maxCoeff()) << i << ", " << j;
  }
  EXPECT_EQ(states, em::kStates);
  // Another control step: the hold follows it (round(0.01 / dt), at least 1).
  EXPECT_EQ(mpc_design(test::example_gains("mpc"), QuadParams(), 0.002).hold, 5);
  EXPECT_EQ(mpc_design(test::example_gains("mpc"), QuadParams(), 0.02).hold, 1);
}

// One solve from a hand-made state about a moving reference, no rotor cap and no active tilt
// row: the MPC's first input is the 100 Hz infinite-horizon LQR's, U = U_ff - K dx.
TEST(Mpc, UnconstrainedFirstInputIsThe100HzLqrs) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> U(-1.0, 1.0);
  std::vector<std::vector<double>> weights = {test::example_gains("mpc")};
  for (int i = 0; i < 5; ++i) {  // random weights within two decades of the example's
    std::vector<double> g = test::example_gains("mpc");
    for (double& v : g) v += 2.0 * U(rng);
    weights.push_back(g);
  }
  for (const std::vector<double>& g : weights) {
    const MpcController c(g);
    const LqrDesign l = lqr_design(g, QuadParams(), 0.01);
    ControlContext ctx;
    for (int trial = 0; trial < 5; ++trial) {
      State s;
      for (int i = 0; i < 12; ++i) s[i] = 0.02 * U(rng);
      s[2] += 1.0;
      ReferenceSample r;
      r.pos = Eigen::Vector3d(0.01 * U(rng), 0.01 * U(rng), 1.0);
      r.vel = Eigen::Vector3d(0.1 * U(rng), 0.1 * U(rng), 0.0);
      r.acc = Eigen::Vector3d(0.2 * U(rng), 0.2 * U(rng), 0.1 * U(rng));
      r.psi = 0.5 * U(rng);
      r.dpsi = 0.1 * U(rng);
      r.ddpsi = 0.1 * U(rng);
      AngleTrig trig{std::sin(s[3]), std::cos(s[3]), std::sin(s[4]),
                     std::cos(s[4]), std::sin(s[5]), std::cos(s[5])};
      const ControlInput in{0.0, s, trig, r, 0.0, {}};
      const auto run = c.start(ctx);
      const ControlOutput out = run->step(in);
      const em::Feedforward ff = em::feedforward(in, ctx);
      const em::ErrorState dx = em::error_state(in, ff, ctx);
      const Inputs lqr = em::feedback(ff, l.K, dx);
      for (int k = 0; k < 4; ++k)
        EXPECT_NEAR(out.U[k], lqr[k], 1e-9 * (1.0 + std::abs(lqr[k] - ff.U[k])))
            << "input " << k << ", trial " << trial;
      // Its commanded attitude: the plan's at the next solve, within the limit here.
      EXPECT_LT(std::abs(out.phi_d), ctx.outer.tilt_limit);
      EXPECT_LT(std::abs(out.theta_d), ctx.outer.tilt_limit);
    }
  }
}

// A demanding flight: the spiral from its 5 m offset with stiff position weights and a tight
// rotor cap (1.3 x hover speed: 1.7 x the hover thrust), so that both the input bounds and
// the tilt limit are active.
SimConfig demanding(std::vector<double>& g) {
  g = test::example_gains("mpc");
  g[em::kQPosXY] = 4.0;
  g[em::kQPosZ] = 4.0;
  SimConfig cfg;
  cfg.duration = 8.0;
  return cfg;
}

TEST(Mpc, CommandedInputsNeverViolateTheRotorBounds) {
  std::vector<double> g;
  const SimConfig cfg = demanding(g);
  const QuadParams p;
  const double hover = std::sqrt(p.m * p.g / (4.0 * p.kt));
  for (double cap : {1.3 * hover, 2.0 * hover}) {
    Scenario sc = make_scenario("nominal");
    sc.max_rotor_speed = cap;
    const auto c = make_controller("mpc", g);
    Recorded rec(*c);
    const SimSummary s = simulate(rec, sc, cfg, SpiralReference());
    EXPECT_EQ(s.status, Status::kOk) << s.reason;
    double lo[4], hi[4];
    mpc_input_bounds(p, cap, lo, hi);
    EXPECT_DOUBLE_EQ(hi[0], 4.0 * p.kt * cap * cap);
    EXPECT_DOUBLE_EQ(hi[1], p.l * p.kt * cap * cap);
    EXPECT_DOUBLE_EQ(hi[3], 2.0 * p.km * cap * cap);
    int at_bound = 0;
    for (const ControlOutput& o : rec.out)
      for (int k = 0; k < 4; ++k) {
        ASSERT_GE(o.U[k], lo[k]) << "input " << k;
        ASSERT_LE(o.U[k], hi[k]) << "input " << k;
        at_bound += o.U[k] == lo[k] || o.U[k] == hi[k];
      }
    if (cap < 1.5 * hover) EXPECT_GT(at_bound, 0);  // the bound was reached, and held
  }
  // No cap: U1 >= 0 still holds.
  const auto c = make_controller("mpc", g);
  Recorded rec(*c);
  simulate(rec, make_scenario("nominal"), cfg, SpiralReference());
  for (const ControlOutput& o : rec.out) ASSERT_GE(o.U[0], 0.0);
}

TEST(Mpc, TiltLimitHoldsOnTheCommandedAttitude) {
  std::vector<double> g;
  SimConfig cfg = demanding(g);
  const QuadParams p;
  for (double tilt : {0.2, 0.4, cfg.outer.tilt_limit}) {
    cfg.outer.tilt_limit = tilt;
    Scenario sc = make_scenario("nominal");
    sc.max_rotor_speed = 2.0 * std::sqrt(p.m * p.g / (4.0 * p.kt));
    const auto c = make_controller("mpc", g);
    Recorded rec(*c);
    Recording r;
    const SimSummary s = simulate(rec, sc, cfg, SpiralReference(), &r);
    EXPECT_EQ(s.status, Status::kOk) << s.reason;
    double worst = 0.0, worst_measured = 0.0;
    for (const ControlOutput& o : rec.out)
      worst = std::max({worst, std::abs(o.phi_d), std::abs(o.theta_d)});
    for (std::size_t k = 0; k < r.t.size(); ++k)
      worst_measured = std::max({worst_measured, std::abs(r.state[12 * k + 3]),
                                 std::abs(r.state[12 * k + 4])});
    // The solver's documented tolerance on a tilt row (docs/model.md, "mpc"): 2e-3 rad.
    EXPECT_LE(worst, tilt + 2e-3) << "tilt " << tilt;
    EXPECT_GT(worst, tilt - 0.05) << "the limit was not active, tilt " << tilt;
    // The flown attitude follows it (the plan is on the linear model): within 0.1 rad.
    EXPECT_LE(worst_measured, tilt + 0.1) << "tilt " << tilt;
  }
}

TEST(Mpc, SampleAndHoldKeepsUBetweenSolves) {
  for (double dt : {0.001, 0.002}) {
    const auto c = make_controller("mpc", test::example_gains("mpc"));
    Recorded rec(*c);
    SimConfig cfg;
    cfg.duration = 1.0;
    cfg.dt = dt;
    simulate(rec, make_scenario("robust", 1), cfg, SpiralReference());
    const int hold = static_cast<int>(std::lround(0.01 / dt));
    ASSERT_GT(rec.out.size(), 3u * hold);
    int changes = 0;
    for (std::size_t k = 1; k < rec.out.size(); ++k) {
      const bool same = rec.out[k].U == rec.out[k - 1].U &&
                        rec.out[k].phi_d == rec.out[k - 1].phi_d &&
                        rec.out[k].theta_d == rec.out[k - 1].theta_d;
      if (k % hold != 0) {
        ASSERT_TRUE(same) << "step " << k << ", dt " << dt;
      } else {
        changes += !same;
      }
    }
    EXPECT_EQ(changes, static_cast<int>((rec.out.size() - 1) / hold));  // every solve moves it
  }
}

TEST(Mpc, FliesTheSpiralOnTheRigidBodyAndRepeatsBitForBit) {
  const auto c = make_controller("mpc", test::example_gains("mpc"));
  Scenario sc = make_scenario("nominal");
  sc.extras.rigid_body = true;
  Recording a, b;
  const SimSummary sa = simulate(*c, sc, SimConfig(), SpiralReference(), &a);
  const SimSummary sb = simulate(*c, sc, SimConfig(), SpiralReference(), &b);
  EXPECT_EQ(sa.status, Status::kOk) << sa.reason;
  EXPECT_LT(sa.itse, 1.0);
  EXPECT_EQ(a.inputs, b.inputs);  // a fixed number of iterations: deterministic
}

}  // namespace
}  // namespace quadbench
