// Wall time of whole 20 s simulations, one core, every controller: `quadbench_bench [reps]`.
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <map>

#include "control/registry.hpp"
#include "sim/simulator.hpp"

int main(int argc, char** argv) {
  using namespace quadbench;
  const int reps = argc > 1 ? std::atoi(argv[1]) : 20;
  const SpiralReference ref;
  const SimConfig cfg;
  const Scenario sc = make_scenario("nominal");
  // Moderate gains by symbol (1 for any other), so that every law flies the whole run.
  const std::map<std::string, double> by_symbol = {
      {"N", 100.0}, {"v", 0.1}, {"kx", 4.0}, {"kv", 4.0}, {"kR", 400.0}, {"kOmega", 40.0}};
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
    const auto t0 = std::chrono::steady_clock::now();
    for (int i = 0; i < reps; ++i) steps += simulate(*ctrl, sc, cfg, ref).steps;
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    std::printf("%-5s %8.3f ms/run %8.1f ns/step (%ld steps)\n", name.c_str(), 1e3 * s / reps,
                1e9 * s / steps, steps / reps);
  }
  return 0;
}
