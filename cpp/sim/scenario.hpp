// The test scenarios of Sec. 5 and the seeded disturbance of the robust one.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <limits>
#include <random>
#include <string>
#include <string_view>
#include <vector>

#include "model/params.hpp"
#include "model/plant_ext.hpp"
#include "sim/disturbances.hpp"
#include "sim/sensors.hpp"

namespace quadbench {

struct Scenario {
  std::string name = "nominal";
  double plant_mass = 5.2;      // kg; the controllers always assume the nominal 5.2 kg
  double dist_amplitude = 0.0;  // m/s^2: d = amplitude sin(frequency t) r, r ~ U[0, 1)
  double dist_frequency = 5.0;  // rad/s
  std::uint64_t seed = 0;       // seeds the disturbance's r stream
  // Optional actuator limit (not in the paper): rotor speeds clipped to this, rad/s.
  double max_rotor_speed = std::numeric_limits<double>::infinity();

  // What a scenario file adds (docs/scenarios.md); the defaults are the paper's plant.
  QuadParams plant;                            // the plant's Table 1 values (plant.m unused)
  PlantExtras extras;                          // rotor lag, linear drag
  std::vector<DisturbanceSpec> disturbances;   // if any, used instead of dist_amplitude
  SensorConfig sensors;                        // noise, bias, delay, sample-and-hold
  bool custom_model = false;  // the controllers' model is not Table 1 (SimConfig::params)

  // Anything beyond the paper's ideal plant, which the simulator's plain loop flies.
  bool featured() const;
};

// "nominal": no disturbance, 5.2 kg. "robust": 6.24 kg (+20 %) and
// d = 2 sin(5 t) r on each translational axis. Throws std::invalid_argument for
// an unknown name, listing the allowed ones.
// A scenario's disturbances for the featured loop: its list, or the legacy fields as
// the one paper disturbance (a featured run of the robust scenario, e.g. with noise).
std::vector<DisturbanceSpec> featured_disturbances(const Scenario& sc);

Scenario make_scenario(std::string_view name, std::uint64_t seed = 0);
const std::vector<std::string>& scenario_names();

// The disturbance stream: one r per axis (x, y, z, in that order) per control step.
// r = (next 64-bit mt19937_64 output >> 11) * 2^-53. Both the engine and the
// conversion are fixed bit for bit by the C++ standard, unlike
// std::uniform_real_distribution, so every platform draws the same stream.
class Disturbance {
 public:
  explicit Disturbance(const Scenario& sc)
      : rng_(sc.seed), amplitude_(sc.dist_amplitude), frequency_(sc.dist_frequency) {}

  Eigen::Vector3d sample(double t) {
    if (amplitude_ == 0.0) return Eigen::Vector3d::Zero();
    const double a = amplitude_ * std::sin(frequency_ * t);
    const double rx = uniform(), ry = uniform(), rz = uniform();
    return {a * rx, a * ry, a * rz};
  }

  double uniform() { return static_cast<double>(rng_() >> 11) * 0x1.0p-53; }

 private:
  std::mt19937_64 rng_;
  double amplitude_, frequency_;
};

}  // namespace quadbench
