// Every result of the batched engine and of the scalar engine, one line per run, with
// ITSE and the peak thrust in hex floats (%a), so that two builds (x86-64 and ARM, or two
// SIMD targets) can be compared bit for bit with diff:
//
//   quadbench_dump_batch [duration_s] > runs.txt
//
// Each built-in law flies its example gains and 31 deterministic perturbations of them
// (a fixed formula, no random numbers) on the scenarios tests/cpp/test_batch.cpp uses.
// The batched engine runs the target QUADBENCH_SIMD names (default: the CPU's best); its
// wall time goes to stderr.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

#include "batch/batch.hpp"
#include "control/registry.hpp"
#include "../tests/cpp/featured_case.hpp"
#include "sim/simulator.hpp"

namespace {

using namespace quadbench;

// The example gains of pyquad/data/example_gains/<name>.json, in param_spec order.
std::vector<double> example_gains(const std::string& name) {
  const std::string path =
      std::string(QUADBENCH_SOURCE_DIR) + "/pyquad/data/example_gains/" + name + ".json";
  std::ifstream in(path);
  if (!in.good()) {
    std::fprintf(stderr, "cannot read %s\n", path.c_str());
    std::exit(1);
  }
  std::stringstream buf;
  buf << in.rdbuf();
  const std::string text = buf.str();
  std::vector<double> gains;
  for (const auto& n : param_spec(name).names) {
    const std::regex entry("\"" + std::regex_replace(n, std::regex("\\."), "\\.") +
                           "\"\\s*:\\s*([-+0-9.eE]+)");
    std::smatch m;
    if (!std::regex_search(text, m, entry)) {
      std::fprintf(stderr, "%s has no value for %s\n", path.c_str(), n.c_str());
      std::exit(1);
    }
    gains.push_back(std::stod(m[1]));
  }
  return gains;
}

// The C++ tests' scenario with every feature.
Scenario featured() { return featured_case(); }

Scenario capped() {
  Scenario sc = make_scenario("nominal");
  sc.max_rotor_speed = 1500.0;
  return sc;
}

constexpr int kRows = 32;

// Row 0: the example gains; row r > 0: gain j times 1 + 0.01 ((37 r + 11 j) mod 31 - 15),
// i.e. within 15 % (31 distinct rows), kept inside the law's bounds.
std::vector<double> rows_of(const std::string& law) {
  const ParamSpec& spec = param_spec(law);
  const std::vector<double> base = example_gains(law);
  std::vector<double> rows;
  for (int r = 0; r < kRows; ++r)
    for (std::size_t j = 0; j < base.size(); ++j) {
      const int step = r == 0 ? 15 : (37 * r + 11 * static_cast<int>(j)) % 31;
      const double f = 1.0 + 0.01 * (step - 15);
      rows.push_back(std::clamp(base[j] * f, spec.lower[j], spec.upper[j]));
    }
  return rows;
}

void line(const char* law, const char* scen, int row, const char* engine, const SimSummary& s) {
  std::printf("%s %s %02d %s itse=%a peak_thrust=%a status=%d steps=%ld\n", law, scen, row,
              engine, s.itse, s.effort.peak_thrust, static_cast<int>(s.status),
              static_cast<long>(s.steps));
}

}  // namespace

int main(int argc, char** argv) {
  using Clock = std::chrono::steady_clock;
  SimConfig cfg;
  cfg.duration = argc > 1 ? std::atof(argv[1]) : 20.0;
  const SpiralReference ref;
  const struct {
    const char* name;
    Scenario sc;
  } scenarios[] = {{"nominal", make_scenario("nominal")},
                   {"robust1", make_scenario("robust", 1)},
                   {"robust2", make_scenario("robust", 2)},
                   {"featured", featured()},
                   {"capped", capped()}};
  const char* const laws[] = {"pid", "bsc", "ibsc", "smc", "ismc", "geo"};
  std::fprintf(stderr, "batched target: %s (%d lanes), duration %g s\n", simd_target().c_str(),
               simd_lanes(), cfg.duration);
  double batched_s = 0.0, scalar_s = 0.0;
  long steps = 0;
  for (const char* law : laws) {
    const std::vector<double> rows = rows_of(law);
    const std::size_t n = param_spec(law).size();
    for (const auto& s : scenarios) {
      auto t0 = Clock::now();
      const std::vector<SimSummary> many =
          simulate_batch(law, rows.data(), kRows, s.sc, cfg, ref, nullptr);
      batched_s += std::chrono::duration<double>(Clock::now() - t0).count();
      for (int r = 0; r < kRows; ++r) {
        const std::vector<double> g(rows.begin() + r * n, rows.begin() + (r + 1) * n);
        t0 = Clock::now();
        const SimSummary one = simulate(*make_controller(law, g), s.sc, cfg, ref);
        scalar_s += std::chrono::duration<double>(Clock::now() - t0).count();
        steps += one.steps;
        line(law, s.name, r, "batched", many[r]);
        line(law, s.name, r, "scalar", one);
      }
    }
  }
  std::fprintf(stderr, "batched %.2f s, scalar %.2f s, %ld steps per engine: %.1f / %.1f ns per step\n",
               batched_s, scalar_s, steps, 1e9 * batched_s / steps, 1e9 * scalar_s / steps);
  return 0;
}
