// One suite over every built-in controller (the five of Sec. 3 and those beyond it), plus the
// simulator's contract: divergence, early abandon and seeded reproducibility.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <utility>
#include <vector>

#include "control/axis_controller.hpp"
#include "control/registry.hpp"
#include "sim/cost.hpp"
#include "sim/simulator.hpp"
#include "test_helpers.hpp"

namespace quadbench {
namespace {

struct Case {
  std::string name;
  std::size_t params;  // Table 2
  // Gains that destabilise the law, by name, over its example gains; empty: the per-axis
  // rule of unstable() (a law whose names are not "axis.symbol" must give them).
  std::vector<std::pair<std::string, double>> unstable = {};
};

class EveryController : public ::testing::TestWithParam<Case> {
 protected:
  std::unique_ptr<Controller> example() const {
    return make_controller(GetParam().name, test::example_gains(GetParam().name));
  }
  // Roll and pitch gains at their upper bounds with the slowest filter (N = 10):
  // the filter's lag then destabilises the attitude loop of every per-axis law.
  // geo and indi differentiate no error, so they get no damping (kOmega = 0) instead: the
  // zero-order hold's lag (and indi's low-pass) then makes the stiffest attitude loop grow.
  // A law with free names gives its own (Case::unstable).
  std::unique_ptr<Controller> unstable() const {
    const ParamSpec& spec = param_spec(GetParam().name);
    std::vector<double> g = test::example_gains(GetParam().name);
    for (const auto& [name, value] : GetParam().unstable) {
      const auto at = std::find(spec.names.begin(), spec.names.end(), name);
      EXPECT_NE(at, spec.names.end()) << name;
      if (at != spec.names.end()) g[at - spec.names.begin()] = value;
    }
    for (std::size_t i = 0; i < g.size() && GetParam().unstable.empty(); ++i) {
      const std::string& n = spec.names[i];
      if (n.rfind("phi.", 0) != 0 && n.rfind("theta.", 0) != 0) continue;
      const std::string sym = n.substr(n.find('.') + 1);
      g[i] = sym == "N" ? 10.0 : sym == "v" || sym == "kOmega" ? spec.lower[i] : spec.upper[i];
    }
    return make_controller(GetParam().name, g);
  }
};

TEST_P(EveryController, ParameterCountAndNamesFollowTable2) {
  const ParamSpec& spec = param_spec(GetParam().name);
  EXPECT_EQ(spec.size(), GetParam().params);
  if (spec.axis_symbols.empty()) {
    // Free names (cascade's PX4 names): each name is its own symbol, none "axis.symbol".
    EXPECT_EQ(spec.symbols, spec.names);
    EXPECT_FALSE(GetParam().unstable.empty());
  } else {
    ASSERT_EQ(spec.axis_symbols.size(), 6u);
    std::size_t count = 0;
    for (const auto& axis : spec.axis_symbols) count += axis.size();
    EXPECT_EQ(spec.size(), count);
    if (spec.uniform()) EXPECT_EQ(spec.size(), 6 * spec.symbols.size());
    EXPECT_EQ(spec.names.front(), "x." + spec.axis_symbols.front().front());
    EXPECT_EQ(spec.names.back().rfind("psi.", 0), 0u);
  }
  for (std::size_t i = 0; i < spec.size(); ++i) {
    EXPECT_LT(spec.lower[i], spec.upper[i]) << spec.names[i];
    if (spec.names[i].size() > 2 && spec.names[i].substr(spec.names[i].size() - 2) == ".N") {
      EXPECT_EQ(spec.lower[i], 10.0);
      EXPECT_EQ(spec.upper[i], 100.0);
    }
  }
}

TEST_P(EveryController, RejectsWrongCountAndOutOfRangeGains) {
  std::vector<double> g = test::example_gains(GetParam().name);
  g.pop_back();
  EXPECT_THROW(make_controller(GetParam().name, g), std::invalid_argument);
  g = test::example_gains(GetParam().name);
  g.back() = -5.0;  // below every lower bound (psi.N's 10, psi.kOmega's 0, cascade's 1, lqr's -4)
  EXPECT_THROW(make_controller(GetParam().name, g), std::invalid_argument);
  g.back() = std::nan("");
  EXPECT_THROW(make_controller(GetParam().name, g), std::invalid_argument);
}

TEST_P(EveryController, HoldsHoverFromHalfMetreOffset) {
  const auto ctrl = example();
  SimConfig cfg;
  cfg.duration = 10.0;
  cfg.initial_state = State::Zero();
  cfg.initial_state.head<3>() << 0.5, -0.5, 1.5;
  const HoverReference hover(Eigen::Vector3d(0.0, 0.0, 1.0));
  Recording rec;
  const SimSummary s = simulate(*ctrl, make_scenario("nominal"), cfg, hover, &rec);
  ASSERT_EQ(s.status, Status::kOk) << s.reason;
  const long n = static_cast<long>(rec.t.size());
  const Eigen::Map<const State> last(rec.state.data() + 12 * (n - 1));
  EXPECT_LT((last.head<3>() - Eigen::Vector3d(0, 0, 1)).norm(), 0.05);
  EXPECT_LT(last.segment<3>(3).cwiseAbs().maxCoeff(), 0.01);
  EXPECT_LT(last.tail<6>().cwiseAbs().maxCoeff(), 0.05);
}

TEST_P(EveryController, TracksTheSpiralWithItsExampleGains) {
  const SimSummary s =
      simulate(*example(), make_scenario("nominal"), SimConfig(), SpiralReference());
  ASSERT_EQ(s.status, Status::kOk) << s.reason;
  EXPECT_TRUE(std::isfinite(s.itse));
  EXPECT_LT(s.itse, 1.0);  // the stated bound for every shipped example
  EXPECT_DOUBLE_EQ(s.t_end, 20.0);
  EXPECT_EQ(s.steps, 20000);
}

TEST_P(EveryController, DivergingGainsReportDivergedAndNeverNaN) {
  Recording rec;
  const SimConfig cfg;
  const SimSummary s =
      simulate(*unstable(), make_scenario("nominal"), cfg, SpiralReference(), &rec);
  EXPECT_EQ(s.status, Status::kDiverged);
  EXPECT_FALSE(s.reason.empty());
  EXPECT_LT(s.t_end, cfg.duration);
  EXPECT_TRUE(std::isfinite(s.itse));
  const double bound = stable_itse_bound(cfg.duration, cfg.position_error_bound,
                                         cfg.outer.tilt_limit, cfg.yaw_error_bound);
  EXPECT_GT(s.cost, bound);
  EXPECT_TRUE(std::isfinite(s.cost));
  for (double v : rec.state) ASSERT_TRUE(std::isfinite(v));
  for (double v : rec.inputs) ASSERT_TRUE(std::isfinite(v));
}

TEST_P(EveryController, ThresholdStopsEarlyWithPartialItseBelowFull) {
  const auto ctrl = example();
  const SimSummary full = simulate(*ctrl, make_scenario("nominal"), SimConfig(), SpiralReference());
  SimConfig cfg;
  cfg.itse_threshold = 0.5 * full.itse;
  const SimSummary part = simulate(*ctrl, make_scenario("nominal"), cfg, SpiralReference());
  EXPECT_EQ(part.status, Status::kAbandoned);
  EXPECT_GT(part.itse, cfg.itse_threshold);
  EXPECT_LE(part.itse, full.itse);
  EXPECT_LT(part.t_end, full.t_end);
  EXPECT_LT(part.steps, full.steps);
  EXPECT_EQ(part.cost, part.itse);
  // A threshold above the full ITSE changes nothing.
  cfg.itse_threshold = 2.0 * full.itse;
  const SimSummary same = simulate(*ctrl, make_scenario("nominal"), cfg, SpiralReference());
  EXPECT_EQ(same.status, Status::kOk);
  EXPECT_EQ(same.itse, full.itse);
}

TEST_P(EveryController, SameSeedRepeatsRobustRunAndAnotherChangesIt) {
  const auto ctrl = example();
  const SimConfig cfg;
  Recording a, b, c;
  const SimSummary sa = simulate(*ctrl, make_scenario("robust", 1), cfg, SpiralReference(), &a);
  const SimSummary sb = simulate(*ctrl, make_scenario("robust", 1), cfg, SpiralReference(), &b);
  const SimSummary sc = simulate(*ctrl, make_scenario("robust", 2), cfg, SpiralReference(), &c);
  EXPECT_EQ(sa.itse, sb.itse);
  EXPECT_EQ(a.state, b.state);
  EXPECT_NE(sa.itse, sc.itse);
  EXPECT_NE(a.state, c.state);
}

// cascade's names are PX4's, not "axis.symbol", so it names its diverging gains: the rate
// loop's D at its bound times K = 5 (K D alpha = 12.5: the derivative feedback through the
// zero-order hold overcorrects and grows).
const Case kCascade{"cascade",
                    25,
                    {{"MC_ROLLRATE_D", 0.01},
                     {"MC_ROLLRATE_K", 5.0},
                     {"MC_PITCHRATE_D", 0.01},
                     {"MC_PITCHRATE_K", 5.0}}};

INSTANTIATE_TEST_SUITE_P(Builtin, EveryController,
                         ::testing::Values(Case{"pid", 24}, Case{"bsc", 18}, Case{"ibsc", 24},
                                           Case{"smc", 30}, Case{"ismc", 36}, Case{"geo", 14},
                                           Case{"indi", 15}, kCascade,
                                           // A pure LQR is stable on its linear model for
                                           // any weights; a position weight at its upper
                                           // bound asks the vehicle, at rest, for the
                                           // spiral's 3.9 m/s at once, and it flips.
                                           Case{"lqr", 11, {{"log10_Q.pos_xy", 6.0}}},
                                           // mpc keeps that flight within the tilt
                                           // limit; there the hover model's vertical
                                           // channel loses m g (1 - cos tilt) of lift,
                                           // which a negligible altitude weight with a
                                           // costly thrust never makes up: it falls.
                                           Case{"mpc",
                                                11,
                                                {{"log10_Q.pos_xy", 6.0},
                                                 {"log10_Q.pos_z", -4.0},
                                                 {"log10_Q.vel_z", -4.0},
                                                 {"log10_R.thrust", 6.0}}}),
                         [](const auto& info) { return info.param.name; });

TEST(Controllers, UnknownNameListsTheAllowedOnes) {
  try {
    param_spec("no-such-law");
    FAIL() << "no exception";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("pid, bsc, ibsc, smc, ismc"), std::string::npos);
  }
}

TEST(Controllers, BscLawIsEquation33) {
  // u = e + dd_ref + a1 de + a2 (de + a1 e), by hand for one axis.
  std::vector<double> g(18, 50.0);
  g[0] = 2.0;  // x.a1
  g[1] = 3.0;  // x.a2
  const auto made = make_controller("bsc", g);
  const auto& c = dynamic_cast<const AxisController&>(*made);
  const AxisSignals s{0.4, -0.3, 0.0, 1.5};
  EXPECT_NEAR(c.law(kX, s), 0.4 + 1.5 + 2.0 * -0.3 + 3.0 * (-0.3 + 2.0 * 0.4), 1e-15);
}

TEST(Controllers, IsmcLawIsEquation64WithTanh) {
  std::vector<double> g(36, 50.0);
  const double beta = 2.0, d1 = 0.5, d2 = 0.7, d3 = 3.0, v = 0.2;
  g[6] = beta;
  g[7] = d1;
  g[8] = d2;
  g[9] = d3;
  g[10] = v;  // y axis
  const auto made = make_controller("ismc", g);
  const auto& c = dynamic_cast<const AxisController&>(*made);
  const AxisSignals s{0.1, 0.2, -0.05, 0.3};
  const double sigma = beta * 0.1 + 0.2 + d1 * -0.05;
  EXPECT_NEAR(c.law(kY, s), beta * 0.2 + 0.3 + d1 * 0.1 + d2 * std::tanh(sigma / v) + d3 * sigma,
              1e-15);
}

// Runs an AxisController through Controller::start(), the virtual path every
// full-state law takes, instead of the simulator's inlined one.
class ThroughStart final : public Controller {
 public:
  explicit ThroughStart(const Controller& inner) : inner_(inner) {}
  const ParamSpec& spec() const override { return inner_.spec(); }
  std::unique_ptr<ControlRun> start(const ControlContext& ctx) const override {
    return inner_.start(ctx);
  }

 private:
  const Controller& inner_;
};

TEST(Simulator, AxisLoopGivesTheSameRunInlinedOrThroughStart) {
  for (const char* name : {"pid", "ismc"}) {
    const auto ctrl = make_controller(name, test::example_gains(name));
    Recording a, b;
    const SimSummary sa = simulate(*ctrl, make_scenario("robust", 3), SimConfig(),
                                   SpiralReference(), &a);
    const SimSummary sb = simulate(ThroughStart(*ctrl), make_scenario("robust", 3), SimConfig(),
                                   SpiralReference(), &b);
    EXPECT_EQ(sa.itse, sb.itse) << name;
    EXPECT_EQ(a.state, b.state) << name;
    EXPECT_EQ(a.inputs, b.inputs) << name;
    EXPECT_EQ(a.command, b.command) << name;
  }
}

// A law that gives up after 0.1 s: simulate() lets its ControllerError through.
class GivesUp final : public Controller {
 public:
  const ParamSpec& spec() const override { return param_spec("bsc"); }
  std::unique_ptr<ControlRun> start(const ControlContext&) const override {
    struct Run final : ControlRun {
      ControlOutput step(const ControlInput& in) override {
        if (in.t >= 0.1) throw ControllerError("gave up at t = " + std::to_string(in.t));
        ControlOutput out;
        out.U[0] = 51.012;
        return out;
      }
    };
    return std::make_unique<Run>();
  }
};

TEST(Simulator, AControllerErrorStopsTheRunAndPropagates) {
  try {
    simulate(GivesUp(), make_scenario("nominal"), SimConfig(), SpiralReference());
    FAIL() << "no exception";
  } catch (const ControllerError& e) {
    EXPECT_NE(std::string(e.what()).find("gave up at t = 0.1"), std::string::npos) << e.what();
  }
}

TEST(Cost, PenaltyExceedsStableBoundAndFallsWithSurvival) {
  const double bound = stable_itse_bound(20.0, 100.0, 0.785, 3.14);
  EXPECT_GT(divergence_penalty(1.0, 20.0, bound), divergence_penalty(10.0, 20.0, bound));
  EXPECT_GT(divergence_penalty(19.99, 20.0, bound), bound);
}

}  // namespace
}  // namespace quadbench
