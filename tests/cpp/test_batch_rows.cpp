// simulate_rows against the scalar simulate(), on every instruction set this CPU has:
// random gains rows of every law, each row on its own scenario and seed (plant mass,
// disturbances, sensors, rotor lag, cap, drag, rigid body or the paper's plant, the laws'
// model and outer loop, trajectories), drawn from a pool so that rows of one kernel call
// mix setups and shapes; many rows diverge, some are abandoned by a threshold. Every
// field of every run bit for bit.
#include <gtest/gtest.h>

#include <cmath>
#include <initializer_list>
#include <cstring>
#include <memory>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include "batch/batch.hpp"
#include "batch_compare.hpp"
#include "control/registry.hpp"
#include "featured_case.hpp"
#include "sim/paths.hpp"
#include "sim/simulator.hpp"
#include "test_helpers.hpp"

namespace quadbench {
namespace {

using test::expect_same_run;
using test::same;

struct Flight {
  Scenario sc;
  SimConfig cfg;
  std::shared_ptr<const Reference> ref;
};

// Scenarios of every kind; each is flown with several seeds.
std::vector<Flight> pool() {
  std::vector<Flight> out;
  SimConfig cfg;
  cfg.duration = 1.2;
  auto spiral = std::make_shared<SpiralReference>();
  auto add = [&](Scenario sc, SimConfig c, std::shared_ptr<const Reference> ref) {
    out.push_back({std::move(sc), c, ref ? ref : spiral});
  };
  add(make_scenario("nominal"), cfg, nullptr);
  add(make_scenario("robust"), cfg, nullptr);
  for (double m : {3.0, 5.9, 8.5}) {  // the paper's loop at other masses and disturbances
    Scenario sc = make_scenario("robust");
    sc.plant_mass = m;
    sc.dist_amplitude = m / 2.0;
    add(sc, cfg, nullptr);
  }
  {  // a cap on the paper's loop
    Scenario sc = make_scenario("robust");
    sc.max_rotor_speed = 1400.0;
    add(sc, cfg, nullptr);
  }
  {  // everything featured, two masses
    Scenario sc = featured_case();
    add(sc, cfg, nullptr);
    sc.plant_mass = 4.1;
    sc.extras.motor_tau = 0.03;
    add(sc, cfg, nullptr);
  }
  {  // lag and drag, no sensors, on a circle and a lemniscate
    Scenario sc = make_scenario("nominal");
    sc.extras.motor_tau = 0.02;
    sc.extras.drag = Eigen::Vector3d(0.3, 0.3, 0.1);
    add(sc, cfg, std::make_shared<CircleReference>(3.0, 0.5, 2.0));
    sc.extras.motor_tau = 0.05;
    sc.plant_mass = 6.0;
    add(sc, cfg, std::make_shared<LemniscateReference>(4.0, 0.4, 1.0));
  }
  {  // sensors only: delays, bias, noise, of two kinds
    Scenario sc = make_scenario("nominal");
    sc.sensors.position = {4, 3};
    sc.sensors.imu = {1, 2};
    sc.sensors.noise_std.setConstant(2e-4);
    sc.sensors.bias[5] = 0.01;
    add(sc, cfg, nullptr);
    sc.sensors.position = {1, 6};
    sc.sensors.bias[2] = -0.05;
    sc.plant_mass = 7.0;
    add(sc, cfg, nullptr);
  }
  {  // rigid bodies: with a cap and lag, with gusts and sensors, with another model
    Scenario sc = make_scenario("robust");
    sc.extras.rigid_body = true;
    sc.max_rotor_speed = 1500.0;
    add(sc, cfg, nullptr);
    sc.max_rotor_speed = 1300.0;
    sc.extras.motor_tau = 0.02;
    sc.plant_mass = 5.5;
    add(sc, cfg, nullptr);
    Scenario g = featured_case();
    g.extras.rigid_body = true;
    add(g, cfg, nullptr);
    Scenario h = make_scenario("nominal");
    h.extras.rigid_body = true;
    h.plant.Jxx = h.plant.Jyy = 0.0682;
    h.plant.Jzz = 0.129;
    h.custom_model = true;
    SimConfig c = cfg;
    c.params = h.plant;
    add(h, c, std::make_shared<HoverReference>(Eigen::Vector3d(1.0, -1.0, 2.0), 0.3));
  }
  {  // the laws' side: tilt limit, thrust floor, corner unit, exact rates, initial state
    Scenario sc = make_scenario("robust");
    sc.plant_mass = 5.0;
    SimConfig c = cfg;
    c.outer.tilt_limit = 0.4;
    c.outer.thrust_floor = 2.0;
    c.corner_scale = 2.0 * 3.141592653589793;
    c.initial_state[2] = 0.5;
    c.initial_state[5] = 0.2;
    add(sc, c, nullptr);
    c.exact_position_rates = true;
    add(sc, c, nullptr);
    Scenario f = featured_case();
    f.plant.Jzz = 0.02;
    add(f, c, nullptr);
  }
  return out;
}

// Each scenario with each seed: the runs rows are drawn from.
std::vector<Flight> seeded(const std::vector<Flight>& scenarios,
                           std::initializer_list<std::uint64_t> seeds) {
  std::vector<Flight> out;
  for (const Flight& r : scenarios)
    for (std::uint64_t seed : seeds) {
      Flight x = r;
      x.sc.seed = seed;
      out.push_back(x);
    }
  return out;
}

std::vector<RowRun> row_runs_of(const std::vector<Flight>& runs) {
  std::vector<RowRun> out;
  for (const Flight& r : runs) out.push_back({&r.sc, &r.cfg, r.ref.get()});
  return out;
}

using RowsEveryTarget = test::EveryTargetTest;

TEST_F(RowsEveryTarget, RowsOfTheirOwnScenarioAndSeedAgreeWithTheScalarEngineBitForBit) {
  ASSERT_FALSE(simd_targets().empty()) << "no SIMD kernel for this CPU";
  const std::vector<Flight> runs = seeded(pool(), {0, 1, 2});
  const std::vector<RowRun> row_runs = row_runs_of(runs);
  std::mt19937_64 rng(5);
  int ok = 0, diverged = 0, abandoned = 0, compared = 0;
  for (const std::string& law : test::batched_laws()) {
    const int n = 72;
    std::vector<double> rows, limits;
    test::draw_rows(law, n, rng, 2, rows, limits);
    std::vector<std::size_t> run_of(n);
    for (int i = 0; i < n; ++i) run_of[i] = rng() % runs.size();
    const std::size_t np = param_spec(law).size();
    std::vector<SimSummary> want(n);
    for (int i = 0; i < n; ++i) {
      const Flight& r = runs[run_of[i]];
      SimConfig one = r.cfg;
      one.itse_threshold = limits[i];
      const std::vector<double> g(rows.begin() + i * np, rows.begin() + (i + 1) * np);
      want[i] = simulate(*make_controller(law, g), r.sc, one, *r.ref);
      ok += want[i].status == Status::kOk;
      diverged += want[i].status == Status::kDiverged;
      abandoned += want[i].status == Status::kAbandoned;
    }
    for (const std::string& target : simd_targets()) {
      set_simd_target(target);
      // One kernel, or three on threads of their own sharing the rows (and the setups'
      // tables, made, extended and let go by whichever kernel gets there).
      for (int threads : {1, 3}) {
        const std::vector<SimSummary> got = simulate_rows(law, rows.data(), n, row_runs,
                                                          run_of.data(), limits.data(), threads);
        ASSERT_EQ(got.size(), static_cast<std::size_t>(n));
        for (int i = 0; i < n; ++i) {
          ++compared;
          expect_same_run(got[i], want[i],
                          law + " row " + std::to_string(i) + " run " +
                              std::to_string(run_of[i]) + " " + target + " threads " +
                              std::to_string(threads));
        }
      }
    }
  }
  // The rows cover every way a run ends.
  EXPECT_GT(ok, 40);
  EXPECT_GT(diverged, 40);
  EXPECT_GT(abandoned, 20);
  EXPECT_GT(compared, 0);
}

TEST_F(RowsEveryTarget, NoRowsAndOneRowPerSetup) {
  ASSERT_FALSE(simd_targets().empty());
  const std::vector<Flight> runs = pool();
  const std::vector<RowRun> row_runs = row_runs_of(runs);
  EXPECT_TRUE(simulate_rows("bsc", nullptr, 0, row_runs, nullptr, nullptr).empty());
  const std::vector<double> g = test::example_gains("ismc");
  std::vector<double> rows;
  std::vector<std::size_t> run_of;
  for (std::size_t i = 0; i < runs.size(); ++i) {
    rows.insert(rows.end(), g.begin(), g.end());
    run_of.push_back(runs.size() - 1 - i);
  }
  const std::vector<SimSummary> got =
      simulate_rows("ismc", rows.data(), runs.size(), row_runs, run_of.data(), nullptr);
  for (std::size_t i = 0; i < runs.size(); ++i) {
    const Flight& r = runs[run_of[i]];
    const SimSummary s = simulate(*make_controller("ismc", g), r.sc, r.cfg, *r.ref);
    EXPECT_EQ(got[i].status, s.status) << i;
    EXPECT_TRUE(same(got[i].itse, s.itse)) << i << ": " << got[i].itse << " vs " << s.itse;
    EXPECT_TRUE(same(got[i].effort.rotor_energy, s.effort.rotor_energy)) << i;
  }
  const std::size_t bad = runs.size();
  EXPECT_THROW(simulate_rows("ismc", rows.data(), 1, row_runs, &bad, nullptr),
               std::invalid_argument);
}

// Rows of one seed share that seed's disturbance draws (batch.cpp keeps at most 64 seeds'
// tables alive, then shares them only while in use): 150 seeds, each flown at three
// (mass, amplitude) cells far apart in the rows, so that some seeds' tables are kept between
// their rows and others are let go and drawn again; every row as the scalar engine flies it.
TEST_F(RowsEveryTarget, RowsOfOneSeedShareItsDrawsAcrossCellsAndAgreeBitForBit) {
  ASSERT_FALSE(simd_targets().empty());
  SimConfig cfg;
  cfg.duration = 0.3;
  const SpiralReference spiral;
  std::vector<Scenario> cells;
  for (int seed = 0; seed < 150; ++seed)
    for (const auto& [m, a] : {std::pair{5.2, 2.0}, {6.5, 9.0}, {4.0, 0.0}}) {
      Scenario sc = make_scenario("robust", static_cast<std::uint64_t>(seed) * 7919);
      sc.plant_mass = m;
      sc.dist_amplitude = a;
      cells.push_back(sc);
    }
  std::vector<RowRun> runs;
  for (const Scenario& sc : cells) runs.push_back({&sc, &cfg, &spiral});
  // Cell-major: a seed's rows are 150 rows apart.
  std::vector<std::size_t> run_of;
  for (std::size_t c = 0; c < 3; ++c)
    for (std::size_t seed = 0; seed < 150; ++seed) run_of.push_back(seed * 3 + c);
  const std::vector<double> g = test::example_gains("bsc");
  std::vector<double> rows;
  for (std::size_t i = 0; i < run_of.size(); ++i) rows.insert(rows.end(), g.begin(), g.end());
  std::vector<SimSummary> want;
  for (std::size_t r : run_of)
    want.push_back(simulate(*make_controller("bsc", g), cells[r], cfg, spiral));
  for (const std::string& target : simd_targets()) {
    set_simd_target(target);
    for (int threads : {1, 2}) {  // two kernels: the seeds' tables shared across threads
      const std::vector<SimSummary> got = simulate_rows("bsc", rows.data(), run_of.size(), runs,
                                                        run_of.data(), nullptr, threads);
      ASSERT_EQ(got.size(), run_of.size());
      for (std::size_t i = 0; i < got.size(); ++i)
        expect_same_run(got[i], want[i],
                        "row " + std::to_string(i) + " " + target + " threads " +
                            std::to_string(threads));
    }
  }
  // The disturbance is felt: the cells of one seed differ.
  EXPECT_FALSE(same(want[0].itse, want[150].itse));
  EXPECT_FALSE(same(want[0].itse, want[1].itse));
}

// The batched engine stepping each row's scalar law lane by lane (simulate_rows_by_lane):
// every registered law, those with lane code too (the pid's AxisController run as a
// ControlRun), and mpc, which has none, against the scalar engine on the same rows.
TEST_F(RowsEveryTarget, EveryLawSteppedLaneByLaneAgreesWithTheScalarEngineBitForBit) {
  ASSERT_FALSE(simd_targets().empty()) << "no SIMD kernel for this CPU";
  const std::vector<Flight> runs = seeded(pool(), {0, 1});
  const std::vector<RowRun> row_runs = row_runs_of(runs);
  std::mt19937_64 rng(11);
  int ok = 0, diverged = 0, abandoned = 0;
  for (const std::string& law : controller_names()) {
    const int n = law == "mpc" ? 40 : 20;
    std::vector<double> rows, limits;
    test::draw_rows(law, n, rng, 2, rows, limits);
    std::vector<std::size_t> run_of(n);
    for (int i = 0; i < n; ++i) run_of[i] = rng() % runs.size();
    const std::size_t np = param_spec(law).size();
    std::vector<std::unique_ptr<Controller>> laws;
    std::vector<const Controller*> ptrs;
    std::vector<SimSummary> want(n);
    for (int i = 0; i < n; ++i) {
      const Flight& r = runs[run_of[i]];
      SimConfig one = r.cfg;
      one.itse_threshold = limits[i];
      const std::vector<double> g(rows.begin() + i * np, rows.begin() + (i + 1) * np);
      laws.push_back(make_controller(law, g));
      ptrs.push_back(laws.back().get());
      want[i] = simulate(*laws.back(), r.sc, one, *r.ref);
      ok += want[i].status == Status::kOk;
      diverged += want[i].status == Status::kDiverged;
      abandoned += want[i].status == Status::kAbandoned;
    }
    for (const std::string& target : simd_targets()) {
      set_simd_target(target);
      for (int threads : {1, 2}) {  // each kernel's lanes start and step their own runs
        const std::vector<SimSummary> got = simulate_rows_by_lane(
            ptrs.data(), n, row_runs, run_of.data(), limits.data(), threads);
        ASSERT_EQ(got.size(), static_cast<std::size_t>(n));
        for (int i = 0; i < n; ++i)
          expect_same_run(got[i], want[i],
                          law + " by lane, row " + std::to_string(i) + " run " +
                              std::to_string(run_of[i]) + " " + target + " threads " +
                              std::to_string(threads));
      }
    }
  }
  EXPECT_GT(ok, 20);
  EXPECT_GT(diverged, 20);
  EXPECT_GT(abandoned, 10);
}

// A law that throws from its step (as a compiled Python law with a bad output does) or
// from its start stops the call with its own exception; the runs in flight are let go.
class Failing final : public Controller {
 public:
  Failing(double when, bool at_start) : when_(when), at_start_(at_start) {}
  const ParamSpec& spec() const override { return param_spec("pid"); }
  std::unique_ptr<ControlRun> start(const ControlContext&) const override {
    if (at_start_) throw ControllerError("failing: start");
    return std::make_unique<Run>(when_);
  }

 private:
  struct Run final : ControlRun {
    explicit Run(double when) : when(when) {}
    ControlOutput step(const ControlInput& in) override {
      if (in.t >= when) throw ControllerError("failing: step at t = " + std::to_string(in.t));
      ControlOutput u;
      u.U[0] = 5.2 * 9.81;
      return u;
    }
    double when;
  };
  double when_;
  bool at_start_;
};

TEST_F(RowsEveryTarget, ALawsExceptionStopsTheCallAndIsRethrown) {
  ASSERT_FALSE(simd_targets().empty());
  const std::vector<Flight> runs = pool();
  const std::vector<RowRun> row_runs = row_runs_of(runs);
  const Failing fine(1e9, false), late(0.05, false), early(0.0, true);
  for (const std::string& target : simd_targets())
    for (int threads : {1, 2}) {  // on two threads: whichever kernel flies the row fails
      set_simd_target(target);
      std::vector<const Controller*> ptrs(9, &fine);
      std::vector<std::size_t> run_of(9, 0);
      ptrs[6] = &late;
      try {
        simulate_rows_by_lane(ptrs.data(), ptrs.size(), row_runs, run_of.data(), nullptr,
                              threads);
        ADD_FAILURE() << "no exception on " << target;
      } catch (const ControllerError& e) {
        EXPECT_NE(std::string(e.what()).find("failing: step at t = 0.05"), std::string::npos)
            << e.what();
      }
      ptrs[6] = &early;
      EXPECT_THROW(simulate_rows_by_lane(ptrs.data(), ptrs.size(), row_runs, run_of.data(),
                                         nullptr, threads),
                   ControllerError);
      ptrs[6] = &fine;  // and a healthy call still flies every row
      const auto got = simulate_rows_by_lane(ptrs.data(), ptrs.size(), row_runs, run_of.data(),
                                             nullptr, threads);
      EXPECT_EQ(got.size(), ptrs.size());
    }
}

}  // namespace
}  // namespace quadbench
