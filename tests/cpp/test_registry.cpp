// The controller registry: the built-in entries and a controller registered at run time.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>

#include "control/registry.hpp"
#include "sim/simulator.hpp"

namespace quadbench {
namespace {

// A throwaway full-state law: thrust by a z PD about hover, roll and pitch torques
// by a PD to level, no yaw torque. Gains: z.kp, z.kd, phi.kp, phi.kd.
class LevelHover final : public Controller {
 public:
  explicit LevelHover(const std::vector<double>& g, const ParamSpec& spec) : g_(g), spec_(spec) {}
  const ParamSpec& spec() const override { return spec_; }
  std::unique_ptr<ControlRun> start(const ControlContext& ctx) const override {
    struct Run final : ControlRun {
      Run(const LevelHover& c, const ControlContext& ctx) : c(c), p(ctx.params) {}
      ControlOutput step(const ControlInput& in) override {
        const State& s = in.state;
        const std::vector<double>& g = c.g_;
        ControlOutput out;
        const double uz = g[0] * (in.ref.pos[2] - s[2]) - g[1] * s[8];
        out.U[0] = (p.g + uz) * p.m / (in.trig.cphi * in.trig.cth);
        out.U[1] = p.Jxx * (-g[2] * s[3] - g[3] * s[9]);
        out.U[2] = p.Jyy * (-g[2] * s[4] - g[3] * s[10]);
        return out;
      }
      const LevelHover& c;
      QuadParams p;
    };
    return std::make_unique<Run>(*this, ctx);
  }

 private:
  std::vector<double> g_;
  const ParamSpec& spec_;
};

ControllerEntry level_hover_entry(const std::string& name) {
  ControllerEntry e;
  e.name = name;
  e.description = "test: hold altitude, level attitude";
  e.beyond_paper = true;
  e.spec.names = {"z.kp", "z.kd", "phi.kp", "phi.kd"};
  e.spec.lower = {0.0, 0.0, 0.0, 0.0};
  e.spec.upper = {50.0, 50.0, 500.0, 100.0};
  e.make = [name](const std::vector<double>& g) {
    return std::make_unique<LevelHover>(g, param_spec(name));
  };
  return e;
}

TEST(Registry, ListsTheFiveOfThePaperThenGeo) {
  const std::vector<std::string> names = controller_names();
  ASSERT_GE(names.size(), 6u);
  EXPECT_EQ(std::vector<std::string>(names.begin(), names.begin() + 6),
            (std::vector<std::string>{"pid", "bsc", "ibsc", "smc", "ismc", "geo"}));
  for (const ControllerEntry& e : controller_entries()) {
    EXPECT_FALSE(e.description.empty()) << e.name;
    EXPECT_EQ(e.spec.controller, e.name);
    EXPECT_EQ(&param_spec(e.name), &controller_entry(e.name).spec);
    if (e.name == "geo") EXPECT_TRUE(e.beyond_paper);
    if (e.name == "pid" || e.name == "bsc" || e.name == "ibsc" || e.name == "smc" ||
        e.name == "ismc")
      EXPECT_FALSE(e.beyond_paper) << e.name;
  }
}

TEST(Registry, RuntimeControllerIsListedBuiltValidatedAndFlown) {
  register_controller(level_hover_entry("level_hover"));
  const std::vector<std::string> names = controller_names();
  EXPECT_NE(std::find(names.begin(), names.end(), "level_hover"), names.end());

  const ParamSpec& spec = param_spec("level_hover");
  EXPECT_EQ(spec.controller, "level_hover");
  EXPECT_EQ(spec.size(), 4u);
  // Symbols derived from the "axis.symbol" names.
  EXPECT_EQ(spec.symbols, (std::vector<std::string>{"kp", "kd"}));
  ASSERT_EQ(spec.axis_symbols.size(), 6u);
  EXPECT_EQ(spec.axis_symbols[kZ], (std::vector<std::string>{"kp", "kd"}));
  EXPECT_TRUE(spec.axis_symbols[kX].empty());
  EXPECT_FALSE(spec.uniform());

  // Its spec is the one make_controller validates against.
  try {
    make_controller("level_hover", {4.0, 4.0, 600.0, 40.0});
    FAIL() << "no exception";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("phi.kp = 600 is outside its range [0, 500]"),
              std::string::npos)
        << e.what();
  }
  EXPECT_THROW(make_controller("level_hover", {4.0, 4.0, 400.0}), std::invalid_argument);

  // From a 0.1 rad roll and 0.5 m below the reference it levels and climbs back.
  const auto ctrl = make_controller("level_hover", {4.0, 4.0, 400.0, 40.0});
  SimConfig cfg;
  cfg.duration = 5.0;
  cfg.initial_state = State::Zero();
  cfg.initial_state[2] = 0.5;
  cfg.initial_state[3] = 0.1;
  Recording rec;
  const SimSummary s = simulate(*ctrl, make_scenario("nominal"), cfg,
                                HoverReference(Eigen::Vector3d(0.0, 0.0, 1.0)), &rec);
  ASSERT_EQ(s.status, Status::kOk) << s.reason;
  const std::size_t last = rec.t.size() - 1;
  EXPECT_NEAR(rec.state[12 * last + 2], 1.0, 0.01);
  EXPECT_NEAR(rec.state[12 * last + 3], 0.0, 1e-6);
}

TEST(Registry, RefusesDuplicateAndMalformedEntries) {
  EXPECT_THROW(register_controller(level_hover_entry("bsc")), std::invalid_argument);
  register_controller(level_hover_entry("level_hover_2"));
  EXPECT_THROW(register_controller(level_hover_entry("level_hover_2")), std::invalid_argument);

  ControllerEntry no_factory = level_hover_entry("no_factory");
  no_factory.make = nullptr;
  EXPECT_THROW(register_controller(no_factory), std::invalid_argument);
  ControllerEntry bad_bounds = level_hover_entry("bad_bounds");
  bad_bounds.spec.lower[1] = 60.0;  // above its upper bound
  EXPECT_THROW(register_controller(bad_bounds), std::invalid_argument);
  ControllerEntry twice = level_hover_entry("twice");
  twice.spec.names[1] = "z.kp";
  EXPECT_THROW(register_controller(twice), std::invalid_argument);
  ControllerEntry empty = level_hover_entry("");
  EXPECT_THROW(register_controller(empty), std::invalid_argument);
  const std::vector<std::string> names = controller_names();
  for (const char* n : {"no_factory", "bad_bounds", "twice"})
    EXPECT_EQ(std::find(names.begin(), names.end(), n), names.end()) << n;
}

TEST(Registry, SpecFromFreeNamesKeepsThemAsSymbols) {
  const ParamSpec spec = spec_from_names("free", {"kp", "kd"}, {0, 0}, {1, 1});
  EXPECT_EQ(spec.symbols, (std::vector<std::string>{"kp", "kd"}));
  EXPECT_TRUE(spec.axis_symbols.empty());
  EXPECT_EQ(spec.describe(), "kp, kd");
}

TEST(Registry, DescribeGroupsAxesWithTheSameSymbols) {
  EXPECT_EQ(param_spec("bsc").describe(), "3 per axis: a1, a2, N");
  EXPECT_EQ(param_spec("geo").describe(), "x, y, z: kx, kv; phi, theta: kR, kOmega, N; psi: kR, kOmega");
}

}  // namespace
}  // namespace quadbench
