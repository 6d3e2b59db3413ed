// docs/extending.md's recipe for both engines, on a throwaway law: a scalar Controller
// registered at run time and its lane law (kernel_law_io.hpp) compiled here, outside the
// engine's lanes/list.hpp, for this build's baseline instruction set, flown by the batched
// kernel through simulate_rows_with - bit for bit the scalar engine's runs, on rows of every
// kind of scenario. A law's own fields, its constants set at a lane's start, its filter, its
// gains and the rotors' speeds (ControlInput::w_prev) all go through the lane interface.
#include <gtest/gtest.h>

#include <xsimd/xsimd.hpp>

#include <algorithm>
#include <random>
#include <string>
#include <vector>

#include "batch/kernel.hpp"
#include "batch_compare.hpp"
#include "control/filter.hpp"
#include "control/registry.hpp"
#include "featured_case.hpp"
#include "sim/simulator.hpp"

namespace quadbench {
namespace {

// The throwaway law: a z PD about the reference (its derivative filtered at z.N) for the
// thrust, roll and pitch PDs to level, and a yaw torque from the rotors' speeds (a small
// term, only so that w_prev is read). Gains: z.kp, z.kd, z.N, phi.kp, phi.kd.
constexpr double kYawFromRotors = 1e-9;

class Throwaway final : public Controller {
 public:
  Throwaway(const std::vector<double>& g, const ParamSpec& spec) : g_(g), spec_(spec) {}
  const ParamSpec& spec() const override { return spec_; }
  std::unique_ptr<ControlRun> start(const ControlContext& ctx) const override {
    struct Run final : ControlRun {
      Run(const Throwaway& c, const ControlContext& ctx)
          : g(c.g_), p(ctx.params), d(ctx.corner_scale * c.g_[2], ctx.dt) {}
      ControlOutput step(const ControlInput& in) override {
        const State& s = in.state;
        const double e = in.ref.pos[2] - s[2];
        const double uz = g[0] * e + g[1] * d.update(e);
        ControlOutput out;
        out.U[0] = (p.g + uz) * p.m / (in.trig.cphi * in.trig.cth);
        out.U[1] = p.Jxx * (-g[3] * s[3] - g[4] * s[9]);
        out.U[2] = p.Jyy * (-g[3] * s[4] - g[4] * s[10]);
        out.U[3] = kYawFromRotors * (in.w_prev[1] + in.w_prev[3] - in.w_prev[0] - in.w_prev[2]);
        return out;
      }
      std::vector<double> g;
      QuadParams p;
      FilteredDerivative d;
    };
    return std::make_unique<Run>(*this, ctx);
  }

 private:
  std::vector<double> g_;
  const ParamSpec& spec_;
};

// The same law for W lanes, operation for operation.
template <class Arch>
struct ThrowawayLane {
  using V = xsimd::batch<double, Arch>;
  using M = xsimd::batch_bool<double, Arch>;
  enum : int { kFy = 0, kFu, kC1, kC2, kCount };

  static void init(const batch::LawInit& in) {
    in.filter_coeffs(kC1, kC2, in.corner_scale * in.gains[2]);
  }
  static batch::LawOut<V> step(batch::LawIO<Arch>& io, const batch::LawIn<V, M>& in) {
    const batch::ModelConsts<V>& p = in.mc;
    const V* s = in.s;
    const V e = in.r.pos[2] - s[2];
    const V uz = io.gain(0) * e + io.gain(1) * io.filter(kFy, kFu, io.ld(kC1), io.ld(kC2), e,
                                                         in.first);
    batch::LawOut<V> out;
    out.U[0] = (p.g + uz) * p.m / (in.trig.cphi * in.trig.cth);
    out.U[1] = p.Jxx * (-(io.gain(3) * s[3]) - io.gain(4) * s[9]);
    out.U[2] = p.Jyy * (-(io.gain(3) * s[4]) - io.gain(4) * s[10]);
    const V* w = in.w_prev;
    out.U[3] = V(kYawFromRotors) * (w[1] + w[3] - w[0] - w[2]);
    out.phi_d = V(0.0);
    out.theta_d = V(0.0);
    return out;
  }
};

void run_throwaway(const batch::Job& job) {
  batch::Lanes<xsimd::default_arch, ThrowawayLane<xsimd::default_arch>>(job).run();
}

const std::string& throwaway_name() {
  static const std::string name = [] {
    const std::string n = "lane_recipe_throwaway";
    ControllerEntry e;
    e.name = n;
    e.description = "test: the lane recipe's throwaway law";
    e.beyond_paper = true;
    e.spec.names = {"z.kp", "z.kd", "z.N", "phi.kp", "phi.kd"};
    e.spec.lower = {0.0, 0.0, 10.0, 0.0, 0.0};
    e.spec.upper = {50.0, 50.0, 100.0, 500.0, 100.0};
    e.make = [n](const std::vector<double>& g) {
      return std::make_unique<Throwaway>(g, param_spec(n));
    };
    register_controller(e);
    return n;
  }();
  return name;
}

struct Flight {
  Scenario sc;
  SimConfig cfg;
};

TEST(LaneRecipe, AThrowawayLawFliesBatchedAsTheScalarEngineBitForBit) {
  const std::string& law = throwaway_name();
  std::vector<Flight> flights;
  SimConfig cfg;
  cfg.duration = 1.5;
  flights.push_back({make_scenario("nominal"), cfg});
  flights.push_back({make_scenario("robust", 3), cfg});
  {
    Scenario lagged = featured_case();  // rotor lag, drag, gusts, sensors
    flights.push_back({lagged, cfg});
    lagged.extras.rigid_body = true;
    lagged.max_rotor_speed = 1500.0;
    flights.push_back({lagged, cfg});
  }
  const HoverReference ref(Eigen::Vector3d(0.0, 0.0, 1.0));
  std::vector<RowRun> runs;
  for (const Flight& f : flights) runs.push_back({&f.sc, &f.cfg, &ref});

  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const ParamSpec& spec = param_spec(law);
  const int n = 40;
  std::vector<double> rows, limits;
  std::vector<std::size_t> run_of;
  for (int i = 0; i < n; ++i) {
    for (std::size_t j = 0; j < spec.size(); ++j)
      rows.push_back(spec.lower[j] + (spec.upper[j] - spec.lower[j]) * u(rng));
    limits.push_back(i % 5 == 1 ? 1e-3 : INFINITY);
    run_of.push_back(static_cast<std::size_t>(i) % runs.size());
  }
  const std::vector<SimSummary> got =
      simulate_rows_with(run_throwaway, law, rows.data(), n, runs, run_of.data(), limits.data());
  ASSERT_EQ(got.size(), static_cast<std::size_t>(n));
  int ok = 0;
  for (int i = 0; i < n; ++i) {
    const Flight& f = flights[run_of[i]];
    SimConfig one = f.cfg;
    one.itse_threshold = limits[i];
    const std::vector<double> g(rows.begin() + i * spec.size(), rows.begin() + (i + 1) * spec.size());
    const SimSummary want = simulate(*make_controller(law, g), f.sc, one, ref);
    ok += want.status == Status::kOk;
    test::expect_same_run(got[i], want, "row " + std::to_string(i) + " run " +
                                            std::to_string(run_of[i]));
  }
  EXPECT_GT(ok, 5);  // the comparison covers flights, not only early ends
}

TEST(LaneRecipe, ALawWithoutALaneIsRefusedByName) {
  const std::string& law = throwaway_name();
  EXPECT_FALSE(batch_supported(law));
  const std::vector<double> g = {10, 5, 50, 100, 20};
  SimConfig cfg;
  const Scenario sc = make_scenario("nominal");
  const HoverReference ref(Eigen::Vector3d(0.0, 0.0, 1.0));
  if (simd_targets().empty()) GTEST_SKIP() << "no SIMD kernel for this CPU";
  try {
    simulate_batch(law, g.data(), 1, sc, cfg, ref, nullptr);
    FAIL() << "no error";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("'" + law + "' has no batched kernel"),
              std::string::npos)
        << e.what();
  }
}

}  // namespace
}  // namespace quadbench
