// evaluate_rows: a batch whose rows each fly their own scenario and seed (the batched
// engine's simulate_rows, or the scalar engine row by row). Every input is checked before
// the GIL is released.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <cmath>
#include <limits>
#include <map>
#include <memory>
#include <sstream>
#include <stdexcept>

#include "batch/batch.hpp"
#include "controller_arg.hpp"
#include "fly_rows.hpp"
#include "scenario_setup.hpp"
#include "sim/simulator.hpp"

namespace py = pybind11;
using namespace quadbench;

namespace {

using Array = py::array_t<double, py::array::c_style | py::array::forcecast>;
using Index = py::array_t<long, py::array::c_style | py::array::forcecast>;

[[noreturn]] void bad(const std::string& msg) { throw std::invalid_argument(msg); }

std::string str(double v) {
  std::ostringstream s;
  s << v;
  return s.str();
}

double limit_of(const py::handle& v) {
  return v.is_none() ? std::numeric_limits<double>::infinity() : v.cast<double>();
}

py::dict evaluate_rows(const py::object& controller, const Array& batch, const py::list& runs,
                       const Index& run_of, const py::object& thresholds, double duration,
                       double dt, const std::string& engine, int threads) {
  bindings::check_engine(engine);
  const bindings::ControllerArg c(controller);
  bindings::check_gains_batch(c, batch);
  const py::ssize_t k = batch.shape(0);
  if (run_of.ndim() != 1 || run_of.shape(0) != k)
    bad("run_of: expected " + std::to_string(k) + " run indices (one per row)");
  // The runs: (scenario, seed, max_rotor_speed or None), each set up once.
  // Runs of the same trajectory share one Reference, so that the batched engine draws its
  // table once (a reference is its trajectory section's, whatever the seed or plant).
  std::vector<ScenarioSetup> setups;
  setups.reserve(runs.size());
  std::map<std::string, std::shared_ptr<const Reference>> references;
  for (const py::handle& item : runs) {
    const py::tuple t = item.cast<py::tuple>();
    if (t.size() != 3) bad("runs: expected (scenario, seed, max_rotor_speed) tuples");
    const py::object scenario = t[0].cast<py::object>();
    setups.push_back(scenario_setup(scenario, duration, dt, t[1].cast<std::uint64_t>(),
                                    limit_of(t[2]), std::numeric_limits<double>::infinity()));
    const bool named = py::isinstance<py::str>(scenario);
    const std::string key =
        named ? std::string("built-in spiral")
              : py::repr(scenario.cast<py::dict>()["trajectory"]).cast<std::string>();
    auto [it, fresh] = references.emplace(key, setups.back().reference);
    if (!fresh) setups.back().reference = it->second;
  }
  std::vector<std::size_t> which(k);
  for (py::ssize_t i = 0; i < k; ++i) {
    const long r = run_of.data()[i];
    if (r < 0 || static_cast<std::size_t>(r) >= setups.size())
      bad("run_of[" + std::to_string(i) + "]: " + std::to_string(r) + " is not a run index");
    which[i] = static_cast<std::size_t>(r);
  }
  return bindings::fly_rows(c, batch, setups, which, thresholds, engine, threads);
}

}  // namespace

namespace quadbench::bindings {

void check_engine(const std::string& engine) {
  if (engine != "auto" && engine != "scalar" && engine != "batched")
    bad("engine: '" + engine + "' is not allowed; allowed: auto, scalar, batched");
}

void check_threads(int threads) {
  if (threads < 1 || threads > kMaxThreads)
    bad("threads: " + std::to_string(threads) + " is not allowed; allowed: an integer from 1 to " +
        std::to_string(kMaxThreads));
}

void check_gains_batch(const ControllerArg& c, const Array& batch) {
  const std::size_t np = c.spec->size();
  if (batch.ndim() != 2 || static_cast<std::size_t>(batch.shape(1)) != np)
    bad("gains_batch: expected a (k x " + std::to_string(np) + ") array for " + c.name +
        ", got shape " +
        (batch.ndim() == 2
             ? "(" + std::to_string(batch.shape(0)) + ", " + std::to_string(batch.shape(1)) + ")"
             : std::to_string(batch.ndim()) + "-D"));
}

py::dict fly_rows(const ControllerArg& c, const Array& batch,
                  const std::vector<ScenarioSetup>& setups, const std::vector<std::size_t>& which,
                  const py::object& thresholds, const std::string& engine, int threads) {
  check_threads(threads);
  const std::size_t np = c.spec->size();
  const py::ssize_t k = batch.shape(0);
  std::vector<double> limit(k, std::numeric_limits<double>::infinity());
  if (!thresholds.is_none()) {
    Array th = thresholds.cast<Array>();
    if (th.ndim() != 1 || th.shape(0) != k)
      bad("thresholds: expected " + std::to_string(k) + " values (one per row), got " +
          std::to_string(th.size()));
    for (py::ssize_t i = 0; i < k; ++i) {
      const double v = th.data()[i];
      if (std::isnan(v) || v <= 0.0)
        bad("thresholds[" + std::to_string(i) + "]: " + str(v) +
            " is not allowed; allowed: a number > 0 (inf for none)");
      limit[i] = v;
    }
  }
  std::vector<std::unique_ptr<Controller>> ctrls;
  ctrls.reserve(k);
  for (py::ssize_t i = 0; i < k; ++i) {
    const double* row = batch.data() + i * np;
    try {
      ctrls.push_back(c.make(std::vector<double>(row, row + np)));
    } catch (const std::invalid_argument& e) {
      bad("gains_batch[" + std::to_string(i) + "]: " + e.what());
    }
  }
  // Lane code, the batched engine stepping each row's scalar law, or the scalar engine.
  const auto path = c.path(engine);
  const bool batched = path != ControllerArg::Path::kScalar;

  py::array_t<double> itse(k), cost(k), t_end(k);
  py::array_t<double> peak_thrust(k), peak_speed(k), thrust_rms(k), energy(k);
  py::array_t<std::int8_t> status(k);
  py::array_t<long> steps(k);
  {
    // Raw pointers taken before the release; no Python object is touched inside.
    double *pi = itse.mutable_data(), *pc = cost.mutable_data(), *pt = t_end.mutable_data();
    double *pu = peak_thrust.mutable_data(), *pw = peak_speed.mutable_data();
    double *pr = thrust_rms.mutable_data(), *pe = energy.mutable_data();
    std::int8_t* ps = status.mutable_data();
    long* pn = steps.mutable_data();
    const double* rows = batch.data();
    py::gil_scoped_release release;
    std::vector<SimSummary> out;
    if (batched) {
      std::vector<RowRun> row_runs;
      for (const ScenarioSetup& s : setups)
        row_runs.push_back({&s.scenario, &s.config, s.reference.get()});
      if (path == ControllerArg::Path::kBatched) {
        out = simulate_rows(c.name, rows, static_cast<std::size_t>(k), row_runs, which.data(),
                            limit.data(), threads);
      } else {
        std::vector<const Controller*> laws;
        for (const auto& ctrl : ctrls) laws.push_back(ctrl.get());
        out = simulate_rows_by_lane(laws.data(), laws.size(), row_runs, which.data(),
                                    limit.data(), threads);
      }
    }
    for (py::ssize_t i = 0; i < k; ++i) {
      SimSummary s;
      if (batched) {
        s = out[i];
      } else {
        const ScenarioSetup& su = setups[which[i]];
        SimConfig cfg = su.config;
        cfg.itse_threshold = limit[i];
        s = simulate(*ctrls[i], su.scenario, cfg, *su.reference);
      }
      pi[i] = s.itse;
      pc[i] = s.cost;
      pt[i] = s.t_end;
      ps[i] = static_cast<std::int8_t>(s.status);
      pn[i] = s.steps;
      pu[i] = s.effort.peak_thrust;
      pw[i] = s.effort.peak_rotor_speed;
      pr[i] = rms_thrust_deviation(s.effort, s.steps);
      pe[i] = s.effort.rotor_energy;
    }
  }
  py::dict d;
  d["itse"] = itse;
  d["cost"] = cost;
  d["status"] = status;
  d["t_end"] = t_end;
  d["steps"] = steps;
  d["peak_thrust"] = peak_thrust;
  d["peak_rotor_speed"] = peak_speed;
  d["thrust_rms_deviation"] = thrust_rms;
  d["rotor_energy"] = energy;
  return d;
}

}  // namespace quadbench::bindings

void bind_rows(py::module_& m) {
  m.def("evaluate_rows", &evaluate_rows, py::arg("controller"), py::arg("gains_batch"),
        py::arg("runs"), py::arg("run_of"), py::arg("thresholds") = py::none(),
        py::arg("duration") = 20.0, py::arg("dt") = 0.001, py::arg("engine") = "auto",
        py::arg("threads") = 1,
        "As evaluate, but row i flies runs[run_of[i]], a (scenario, seed, max_rotor_speed "
        "or None) tuple: rows of different scenarios and seeds in one call, side by side in "
        "the batched engine's lanes (engine 'auto' or 'batched'; 'scalar' flies them one by "
        "one in the reference engine, as Python laws always are). Same results either way, "
        "and for any threads.");
}
