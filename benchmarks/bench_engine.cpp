// Wall time of whole 20 s simulations on one core, every built-in controller, in the
// scalar engine and the batched SIMD one: `quadbench_bench [reps]`. QUADBENCH_SIMD=avx2
// (or sse2, ...) forces a narrower target than the CPU's best.
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <map>

#include "batch/batch.hpp"
#include "control/registry.hpp"
#include "sim/simulator.hpp"

int main(int argc, char** argv) {
  using namespace quadbench;
  using Clock = std::chrono::steady_clock;
  const int reps = argc > 1 ? std::atoi(argv[1]) : 32;
  const SpiralReference ref;
  const SimConfig cfg;
  const Scenario sc = make_scenario("nominal");
  // Moderate gains by symbol (1 for any other), so that every law flies the whole run.
  const std::map<std::string, double> by_symbol = {
      {"N", 100.0}, {"v", 0.1}, {"kx", 4.0}, {"kv", 4.0}, {"kR", 400.0}, {"kOmega", 40.0}};
  std::printf("batched target: %s (%d lanes)\n", simd_target().c_str(), simd_lanes());
  std::printf("%-5s %12s %12s %12s %8s\n", "law", "scalar ms", "batched ms", "ns/step", "ratio");
  for (const auto& name : controller_names()) {
    const ParamSpec& spec = param_spec(name);
    std::vector<double> gains(spec.size());
    for (std::size_t i = 0; i < gains.size(); ++i) {
      const auto it = by_symbol.find(spec.names[i].substr(spec.names[i].find('.') + 1));
      gains[i] = it == by_symbol.end() ? 1.0 : it->second;
    }
    auto ctrl = make_controller(name, gains);
    simulate(*ctrl, sc, cfg, ref);  // warm-up
    long steps = 0;
    auto t0 = Clock::now();
    for (int i = 0; i < reps; ++i) steps += simulate(*ctrl, sc, cfg, ref).steps;
    const double scalar = std::chrono::duration<double>(Clock::now() - t0).count() / reps;
    double batched = 0.0;
    if (batch_supported(name) && simd_target() != "scalar") {
      std::vector<double> rows;
      for (int i = 0; i < reps; ++i) rows.insert(rows.end(), gains.begin(), gains.end());
      simulate_batch(name, rows.data(), 1, sc, cfg, ref, nullptr);  // warm-up
      t0 = Clock::now();
      simulate_batch(name, rows.data(), reps, sc, cfg, ref, nullptr);
      batched = std::chrono::duration<double>(Clock::now() - t0).count() / reps;
    }
    std::printf("%-5s %12.3f %12.3f %12.1f %8.2f\n", name.c_str(), 1e3 * scalar, 1e3 * batched,
                1e9 * batched * reps / steps, batched > 0 ? scalar / batched : 0.0);
  }
  return 0;
}
