// A scenario as the Python layer passes it - a built-in name ("nominal", "robust") or
// the validated data of a scenario file (pyquad.scenarios) - turned into what the
// simulator runs: the Scenario, the run's SimConfig and the reference trajectory.
#pragma once

#include <pybind11/pybind11.h>

#include <memory>

#include "sim/scenario.hpp"
#include "sim/simulator.hpp"
#include "sim/trajectory.hpp"

namespace quadbench {

struct ScenarioSetup {
  Scenario scenario;
  SimConfig config;
  std::shared_ptr<const Reference> reference;
};

// duration, dt, seed and max_rotor_speed are the run's (the Python layer resolves a
// file's [run] and [plant] max_rotor_speed against explicit options); the rest comes
// from the data. Throws std::invalid_argument naming what is wrong.
ScenarioSetup scenario_setup(const pybind11::object& scenario, double duration, double dt,
                             std::uint64_t seed, double max_rotor_speed, double itse_threshold);

}  // namespace quadbench
