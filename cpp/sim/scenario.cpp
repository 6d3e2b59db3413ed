#include "sim/scenario.hpp"

#include <stdexcept>

namespace quadbench {

bool Scenario::featured() const {
  const QuadParams table1;
  const bool same_plant = plant.g == table1.g && plant.Jxx == table1.Jxx &&
                          plant.Jyy == table1.Jyy && plant.Jzz == table1.Jzz &&
                          plant.l == table1.l && plant.Jr == table1.Jr && plant.kt == table1.kt &&
                          plant.km == table1.km;
  return !same_plant || custom_model || extras.rigid_body || extras.motor_tau > 0.0 || !extras.drag.isZero(0.0) ||
         !disturbances.empty() || !sensors.ideal();
}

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

std::vector<DisturbanceSpec> featured_disturbances(const Scenario& sc) {
  std::vector<DisturbanceSpec> specs = sc.disturbances;
  if (specs.empty() && sc.dist_amplitude != 0.0) {
    DisturbanceSpec paper;
    paper.amplitude = sc.dist_amplitude;
    paper.frequency = sc.dist_frequency;
    specs.push_back(paper);
  }
  return specs;
}

}  // namespace quadbench
