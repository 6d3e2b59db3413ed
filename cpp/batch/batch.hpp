// The batched engine: many candidates' runs of one law, stepped in
// SIMD lanes (kernel.hpp), with the scalar engine's results to the last bits of
// sin, cos, atan and tanh. The scalar simulate() stays the reference implementation,
// the only one that records, and the one Python laws and run-time registered laws use.
#pragma once

#include <string>
#include <vector>

#include "sim/simulator.hpp"

namespace quadbench {

namespace batch {
struct Job;
}

// The instruction sets this build has kernels for and this CPU runs, best first
// ("avx512", "avx2", "sse2", "neon"); "scalar" means the batched engine is off.
std::vector<std::string> simd_targets();
// The one in use: the best, unless set_simd_target() or the environment variable
// QUADBENCH_SIMD (read once, at first use) chose another.
std::string simd_target();
// "auto" (the best), "scalar" or one of simd_targets(); anything else throws
// std::invalid_argument naming what is allowed.
void set_simd_target(const std::string& name);
// Lanes per vector of the target in use (1 for "scalar").
int simd_lanes();

// Whether the built-in law `name` has a batched kernel (the laws of batch/lanes/list.hpp).
bool batch_supported(const std::string& name);

// simulate() of law `name` with each row of gains (count x spec size, row-major,
// already validated), row i abandoned once its ITSE exceeds thresholds[i]. Throws
// std::invalid_argument if the law has no kernel or the target is "scalar".
std::vector<SimSummary> simulate_batch(const std::string& name, const double* gains,
                                       std::size_t count, const Scenario& sc,
                                       const SimConfig& cfg, const Reference& ref,
                                       const double* thresholds);

// One run of simulate_rows: its scenario and seed (sc.seed), its config and reference.
// Every row's run must have the same duration and dt.
struct RowRun {
  const Scenario* scenario;
  const SimConfig* config;
  const Reference* reference;
};

// simulate() of law `name` with each row i of gains (count x spec size, row-major, already
// validated) on runs[run_of[i]], abandoned once its ITSE exceeds thresholds[i] (null: each
// run's config's itse_threshold): rows of different scenarios and seeds side by side in
// the lanes, each with its own constants and tables. Rows whose runs differ in the loop's
// structure (plain or featured loop, rotor lag, drag, rigid body, sensors, rotor cap, exact
// position rates, run length) fly in separate kernel calls. Throws as simulate_batch.
// threads > 1: up to that many kernels fly each call's rows at once, on threads of their
// own, taking rows from one queue as their lanes free up; the results are the same bits
// (each row's run does not depend on the lane or kernel it flies in).
std::vector<SimSummary> simulate_rows(const std::string& name, const double* gains,
                                      std::size_t count, const std::vector<RowRun>& runs,
                                      const std::size_t* run_of, const double* thresholds,
                                      int threads = 1);

// simulate_rows with a kernel of one's own: run(job) flies a job's rows, as the run_<isa>
// functions of job.hpp do (e.g. a Lanes<Arch, MyLane<Arch>> of a lane law compiled
// elsewhere); `name` is the registry entry whose spec the gains follow. For a law outside
// batch/lanes/list.hpp (tests/cpp/test_lane_recipe.cpp flies a throwaway law so).
using KernelFn = void (*)(const batch::Job&);
std::vector<SimSummary> simulate_rows_with(KernelFn run, const std::string& name,
                                           const double* gains, std::size_t count,
                                           const std::vector<RowRun>& runs,
                                           const std::size_t* run_of, const double* thresholds,
                                           int threads = 1);

// simulate_rows of laws with no lane code (mpc, a compiled Python law, a C++ plugin):
// row i flies ctrls[i] (each its own gains; shared read-only, start() called from the
// kernels' threads) on runs[run_of[i]]. Each lane steps its row's scalar ControlRun on that lane's
// inputs, exactly as the scalar engine does, while the plant, sensors, reference and cost
// stay vectorised: the same results as simulate(), bit for bit. A law's exception
// (e.g. a compiled law's bad output) stops the call and is rethrown, as simulate() would.
std::vector<SimSummary> simulate_rows_by_lane(const Controller* const* ctrls, std::size_t count,
                                              const std::vector<RowRun>& runs,
                                              const std::size_t* run_of,
                                              const double* thresholds, int threads = 1);

}  // namespace quadbench
