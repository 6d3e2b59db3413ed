#include "sim/scenario.hpp"

#include <stdexcept>

namespace quadbench {

const std::vector<std::string>& scenario_names() {
  static const std::vector<std::string> names = {"nominal", "robust"};
  return names;
}

Scenario make_scenario(std::string_view name, std::uint64_t seed) {
  Scenario sc;
  sc.name = std::string(name);
  sc.seed = seed;
  if (name == "nominal") return sc;
  if (name == "robust") {
    sc.plant_mass = 5.2 * 1.2;
    sc.dist_amplitude = 2.0;
    sc.dist_frequency = 5.0;
    return sc;
  }
  throw std::invalid_argument("scenario: unknown name '" + std::string(name) +
                              "'; allowed: nominal, robust");
}

}  // namespace quadbench
