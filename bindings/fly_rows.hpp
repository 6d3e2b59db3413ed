// What `evaluate` and `evaluate_rows` share (bind_rows.cpp): the checks of their engine,
// gains and thresholds, and the rows flown - each row of the gains batch on its setup, in
// the batched engine (lane code, or each lane stepping its row's scalar law) or the scalar
// one - into the dict of k-arrays the Python layer reads.
#pragma once

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <cmath>
#include <cstddef>
#include <string>
#include <vector>

#include "controller_arg.hpp"
#include "scenario_setup.hpp"
#include "sim/simulator.hpp"

namespace quadbench::bindings {

using Array = pybind11::array_t<double, pybind11::array::c_style | pybind11::array::forcecast>;

// ValueError unless engine is auto, scalar or batched.
void check_engine(const std::string& engine);
// ValueError unless batch is (k x the law's gain count).
void check_gains_batch(const ControllerArg& c, const Array& batch);

// ValueError unless threads is from 1 to kMaxThreads.
constexpr int kMaxThreads = 256;
void check_threads(int threads);

// Row i of batch on setups[which[i]], abandoned past thresholds[i] (None: none); every
// input checked before the GIL is released. threads: the batched engine's kernels sharing
// the rows (simulate_rows); the scalar engine flies them on this thread.
pybind11::dict fly_rows(const ControllerArg& c, const Array& batch,
                        const std::vector<ScenarioSetup>& setups,
                        const std::vector<std::size_t>& which, const pybind11::object& thresholds,
                        const std::string& engine, int threads = 1);

// RMS of U1's deviation from hover over a run's steps (0 for a run of none).
inline double rms_thrust_deviation(const Effort& e, long steps) {
  return steps > 0 ? std::sqrt(e.thrust_dev_sq / steps) : 0.0;
}

}  // namespace quadbench::bindings
