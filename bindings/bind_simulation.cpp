// simulate, evaluate and integrate_plant. Every input is checked before the GIL
// is released and anything runs; a bad one raises ValueError naming it.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>

#include "batch/batch.hpp"
#include "control/registry.hpp"
#include "sim/cost.hpp"
#include "model/mixing.hpp"
#include "model/rigid_body.hpp"
#include "sim/simulator.hpp"
#include "controller_arg.hpp"
#include "fly_rows.hpp"
#include "plugin_law.hpp"
#include "python_law.hpp"
#include "scenario_setup.hpp"
#include "timed_law.hpp"

namespace py = pybind11;
using namespace quadbench;

namespace {

using Array = py::array_t<double, py::array::c_style | py::array::forcecast>;

[[noreturn]] void bad(const std::string& msg) { throw std::invalid_argument(msg); }

std::string str(double v) {
  std::ostringstream s;
  s << v;
  return s.str();
}

// Copies a row-major buffer into a new (rows x cols) numpy array.
py::array_t<double> to_array(const std::vector<double>& v, py::ssize_t cols) {
  const py::ssize_t rows = cols ? static_cast<py::ssize_t>(v.size()) / cols : 0;
  if (cols == 1) return py::array_t<double>(rows, v.data());
  return py::array_t<double>({rows, cols}, v.data());
}

double threshold_from(const py::object& t, const char* name) {
  if (t.is_none()) return std::numeric_limits<double>::infinity();
  const double v = t.cast<double>();
  if (std::isnan(v) || v <= 0.0)
    bad(std::string(name) + ": " + str(v) + " is not allowed; allowed: a number > 0, or None");
  return v;
}

double inf_if_none(const py::object& v) {
  return v.is_none() ? std::numeric_limits<double>::infinity() : v.cast<double>();
}

// The effort of one run as the Python layer names it.
py::dict effort_dict(const Effort& e, long steps) {
  py::dict d;
  d["peak_thrust"] = e.peak_thrust;
  d["peak_rotor_speed"] = e.peak_rotor_speed;
  d["thrust_rms_deviation"] = bindings::rms_thrust_deviation(e, steps);
  d["rotor_energy"] = e.rotor_energy;
  return d;
}

py::dict summary_dict(const SimSummary& s) {
  py::dict d;
  d["itse"] = s.itse;
  d["cost"] = s.cost;
  d["status"] = status_name(s.status);
  d["reason"] = s.reason;
  d["t_end"] = s.t_end;
  d["steps"] = s.steps;
  d["effort"] = effort_dict(s.effort, s.steps);
  return d;
}

std::vector<double> gains_vector(const Array& g, const char* name) {
  if (g.ndim() != 1)
    bad(std::string(name) + ": expected a 1-D sequence of numbers, got a " +
        std::to_string(g.ndim()) + "-D array");
  return std::vector<double>(g.data(), g.data() + g.size());
}

}  // namespace

using quadbench::bindings::ControllerArg;

void bind_simulation(py::module_& m) {
  m.def(
      "simulate",
      [](const py::object& controller, const Array& gains, const py::object& scenario,
         double duration, double dt, std::uint64_t seed, const py::object& itse_threshold,
         const py::object& max_rotor_speed) {
        const ControllerArg c(controller);
        const ScenarioSetup setup =
            scenario_setup(scenario, duration, dt, seed, inf_if_none(max_rotor_speed),
                           threshold_from(itse_threshold, "itse_threshold"));
        auto ctrl = c.make(gains_vector(gains, "gains"));
        Recording rec;
        SimSummary sum;
        {
          py::gil_scoped_release release;
          sum = simulate(*ctrl, setup.scenario, setup.config, *setup.reference, &rec);
        }
        py::dict d = summary_dict(sum);
        d["t"] = to_array(rec.t, 1);
        d["state"] = to_array(rec.state, 12);
        d["reference"] = to_array(rec.reference, 4);
        d["command"] = to_array(rec.command, 2);
        d["U"] = to_array(rec.inputs, 4);
        d["errors"] = to_array(rec.errors, 6);
        d["rotor_speeds"] = to_array(rec.rotor, 4);
        return d;
      },
      py::arg("controller"), py::arg("gains"), py::arg("scenario") = "nominal",
      py::arg("duration") = 20.0, py::arg("dt") = 0.001, py::arg("seed") = 0,
      py::arg("itse_threshold") = py::none(), py::arg("max_rotor_speed") = py::none(),
      "One closed-loop run on the spiral of Eq. 67, recording every control step. Returns a "
      "dict: summary (itse of Eq. 68, cost, status, reason, t_end s, steps) and arrays t (n), "
      "state (n x 12), reference (n x 4: xd, yd, zd, psi_d), command (n x 2: phi_d, theta_d), "
      "U (n x 4), errors (n x 6), rotor_speeds (n x 4, rad/s). controller is a registered name "
      "or a PythonController (whose update runs with the GIL taken per control step); a Python "
      "law that fails raises ControllerError.");

  m.def(
      "law_step_time",
      [](const py::object& controller, const Array& gains, const py::object& scenario,
         double duration, double dt, std::uint64_t seed, const py::object& max_rotor_speed,
         int repeats) {
        if (repeats < 1 || repeats > 1000)
          bad("repeats: " + std::to_string(repeats) + " is not allowed; allowed: 1 to 1000");
        const ControllerArg c(controller);
        const ScenarioSetup setup = scenario_setup(scenario, duration, dt, seed,
                                                   inf_if_none(max_rotor_speed),
                                                   std::numeric_limits<double>::infinity());
        double best = std::numeric_limits<double>::infinity();
        long steps = 0;
        for (int i = 0; i < repeats; ++i) {
          TimedLaw law(c.make(gains_vector(gains, "gains")));
          {
            py::gil_scoped_release release;  // a Python law takes it per step
            simulate(law, setup.scenario, setup.config, *setup.reference, nullptr);
          }
          if (law.steps() > 0) best = std::min(best, law.seconds() / law.steps());
          steps = law.steps();
        }
        py::dict d;
        d["seconds_per_step"] = best;
        d["steps"] = steps;
        return d;
      },
      py::arg("controller"), py::arg("gains"), py::arg("scenario") = "nominal",
      py::arg("duration") = 20.0, py::arg("dt") = 0.001, py::arg("seed") = 0,
      py::arg("max_rotor_speed") = py::none(), py::arg("repeats") = 3,
      "The law's own compute time per control step on the scalar engine: the run flown "
      "`repeats` times with the clock read around each of the law's steps (its cost "
      "subtracted); the best run's mean, in seconds, and the steps of a run.");

  m.def(
      "evaluate",
      [](const py::object& controller, const Array& batch, const py::object& scenario,
         double duration, double dt, std::uint64_t seed, const py::object& thresholds,
         const py::object& max_rotor_speed, const std::string& engine, int threads) {
        bindings::check_engine(engine);
        const ControllerArg c(controller);
        std::vector<ScenarioSetup> setups;
        setups.push_back(scenario_setup(scenario, duration, dt, seed,
                                        inf_if_none(max_rotor_speed),
                                        std::numeric_limits<double>::infinity()));
        bindings::check_gains_batch(c, batch);
        const std::vector<std::size_t> which(static_cast<std::size_t>(batch.shape(0)), 0);
        return bindings::fly_rows(c, batch, setups, which, thresholds, engine, threads);
      },
      py::arg("controller"), py::arg("gains_batch"), py::arg("scenario") = "nominal",
      py::arg("duration") = 20.0, py::arg("dt") = 0.001, py::arg("seed") = 0,
      py::arg("thresholds") = py::none(), py::arg("max_rotor_speed") = py::none(),
      py::arg("engine") = "auto", py::arg("threads") = 1,
      "ITSE of a (k x p) batch of gain vectors, one C++ call, no trajectories recorded. "
      "Returns a dict of k-arrays: itse, cost, status (0 ok, 1 diverged, 2 abandoned), "
      "t_end, steps, and the effort over the steps taken: peak_thrust (max U1, N), "
      "peak_rotor_speed (rad/s), thrust_rms_deviation (RMS of U1 - plant mass g, N), "
      "rotor_energy (integral of km sum w_i^3, J). thresholds[i] abandons row i once its ITSE "
      "exceeds it. engine: 'auto' (the batched SIMD engine for built-in laws, else scalar), "
      "'scalar' (the reference engine) or 'batched' (an error if unavailable). threads: "
      "the batched engine's kernels sharing the rows, each on a thread of its own (the "
      "same results for any count; the scalar engine flies them on this thread).");

  m.def("simd_targets", &simd_targets,
        "The batched engine's instruction sets this build and CPU have, best first.");
  m.def("simd_target", &simd_target, "The instruction set the batched engine uses ('scalar': off).");
  m.def("simd_lanes", &simd_lanes, "Candidates per vector of the target in use.");
  m.def(
      "batched_controllers",
      [] {
        std::vector<std::string> out;
        for (const std::string& name : controller_names())
          if (batch_supported(name)) out.push_back(name);
        return out;
      },
      "The registry's laws that the batched engine flies (cpp/batch/lanes/list.hpp); the "
      "others fly on the scalar engine.");
  m.def("set_simd_target", &set_simd_target, py::arg("name"),
        "Use this instruction set: 'auto', 'scalar' or one of simd_targets().");

  m.def(
      "integrate_plant",
      [](const Array& state0, const Array& inputs, double dt, double mass,
         const py::object& disturbance) {
        if (state0.ndim() != 1 || state0.size() != 12)
          bad("state0: expected 12 values [x, y, z, phi, theta, psi, dx, ..., dpsi], got " +
              std::to_string(state0.size()));
        if (inputs.ndim() != 2 || inputs.shape(1) != 4)
          bad("inputs: expected an (n x 4) array of U1..U4");
        if (!std::isfinite(dt) || dt <= 0.0)
          bad("dt: " + str(dt) + " is not allowed; allowed: a finite step > 0 s");
        if (!std::isfinite(mass) || mass <= 0.0)
          bad("mass: " + str(mass) + " is not allowed; allowed: a finite mass > 0 kg");
        const py::ssize_t n = inputs.shape(0);
        std::vector<double> u(inputs.data(), inputs.data() + inputs.size()), dist;
        for (double v : u)
          if (!std::isfinite(v)) bad("inputs: every value must be finite");
        if (!disturbance.is_none()) {
          Array d = disturbance.cast<Array>();
          if (d.ndim() != 2 || d.shape(0) != n || d.shape(1) != 3)
            bad("disturbance: expected an (n x 3) array matching inputs (n = " + std::to_string(n) +
                ")");
          dist.assign(d.data(), d.data() + d.size());
        }
        State s0 = Eigen::Map<const State>(state0.data());
        if (!s0.allFinite()) bad("state0: every value must be finite");
        std::vector<double> out;
        {
          py::gil_scoped_release release;
          out = integrate_plant(s0, u, dt, mass, dist);
        }
        return to_array(out, 12);
      },
      py::arg("state0"), py::arg("inputs"), py::arg("dt") = 0.001, py::arg("mass") = 5.2,
      py::arg("disturbance") = py::none(),
      "The plant (Eq. 1 as corrected) and RK4 alone: inputs (n x 4) held step by step, Wr "
      "from their mixing, optional disturbance (n x 3, m/s^2). Returns (n + 1) x 12 states.");

  m.def(
      "integrate_rigid_body",
      [](const Array& state0, const Array& rotor_speeds, double dt, double mass, double Jr) {
        if (state0.ndim() != 1 || state0.size() != 12)
          bad("state0: expected 12 values [x, y, z, phi, theta, psi, dx, ..., dpsi]");
        if (rotor_speeds.ndim() != 2 || rotor_speeds.shape(1) != 4)
          bad("rotor_speeds: expected an (n x 4) array of w1..w4 (rad/s)");
        if (!std::isfinite(dt) || dt <= 0.0)
          bad("dt: " + str(dt) + " is not allowed; allowed: a finite step > 0 s");
        if (!std::isfinite(mass) || mass <= 0.0)
          bad("mass: " + str(mass) + " is not allowed; allowed: a finite mass > 0 kg");
        if (!std::isfinite(Jr) || Jr < 0.0)
          bad("Jr: " + str(Jr) + " is not allowed; allowed: a finite inertia >= 0 kg m^2");
        const py::ssize_t n = rotor_speeds.shape(0);
        const std::vector<double> w(rotor_speeds.data(), rotor_speeds.data() + 4 * n);
        for (double v : w)
          if (!std::isfinite(v) || v < 0.0) bad("rotor_speeds: every value must be finite, >= 0");
        const State s0 = Eigen::Map<const State>(state0.data());
        if (!s0.allFinite()) bad("state0: every value must be finite");
        std::vector<double> out;
        out.reserve(17 * (n + 1));
        {
          py::gil_scoped_release release;
          QuadParams p;
          p.Jr = Jr;
          const PlantExtras extras;  // no lag, no drag
          RigidState s = rigid_from_state(s0, 0.0);
          out.insert(out.end(), s.data(), s.data() + 17);
          for (py::ssize_t k = 0; k < n; ++k) {
            const Eigen::Vector4d wk = Eigen::Map<const Eigen::Vector4d>(w.data() + 4 * k);
            ExtInput in;
            in.U = inputs_from_speeds_squared(p, wk.cwiseAbs2());
            in.wr = -wk[0] + wk[1] - wk[2] + wk[3];
            s.tail<4>() = wk;
            s = rk4_rigid_step(p, mass, extras, s, in, dt);
            out.insert(out.end(), s.data(), s.data() + 17);
          }
        }
        return to_array(out, 17);
      },
      py::arg("state0"), py::arg("rotor_speeds"), py::arg("dt") = 0.001, py::arg("mass") = 5.2,
      py::arg("Jr") = 6e-5,
      "The rigid-body plant (docs/model.md) and RK4 alone, Table 1's vehicle (mass and Jr as "
      "given): rotor speeds (n x 4, rad/s) held step by step, no lag or drag, from the 12-state "
      "state0. Returns (n + 1) x 17 states [x, y, z, vx, vy, vz, qw, qx, qy, qz, p, q, r, "
      "w1..w4] (rotor columns: the speeds held over the step that ended there; 0 at the start).");

  m.def(
      "rotor_speeds_squared",
      [](const Array& U) {
        const bool one = U.ndim() == 1 && U.size() == 4;
        if (!one && !(U.ndim() == 2 && U.shape(1) == 4))
          bad("U: expected 4 values U1..U4 or an (n x 4) array of them");
        const py::ssize_t n = one ? 1 : U.shape(0);
        std::vector<double> out(4 * n);
        const QuadParams p;
        for (py::ssize_t k = 0; k < n; ++k) {
          const Eigen::Vector4d w2 =
              rotor_speeds_squared(p, Eigen::Map<const Inputs>(U.data() + 4 * k));
          std::copy(w2.data(), w2.data() + 4, out.begin() + 4 * k);
        }
        return one ? py::array_t<double>(4, out.data()) : to_array(out, 4);
      },
      py::arg("U"),
      "Squared rotor speeds (rad^2/s^2, before any clipping) that produce U under the + "
      "mixing: (4,) -> (4,), (n x 4) -> (n x 4).");

  m.def(
      "stable_itse_bound",
      [](double duration) {
        const SimConfig cfg;
        return stable_itse_bound(duration, cfg.position_error_bound, cfg.outer.tilt_limit,
                                 cfg.yaw_error_bound);
      },
      py::arg("duration") = 20.0,
      "Upper bound on any non-diverged run's ITSE; a diverged run costs bound (2 - t_end/T).");

  const SimConfig cfg;
  const QuadParams p;
  py::dict params;
  params["m"] = p.m;
  params["g"] = p.g;
  params["Jxx"] = p.Jxx;
  params["Jyy"] = p.Jyy;
  params["Jzz"] = p.Jzz;
  params["l"] = p.l;
  params["Jr"] = p.Jr;
  params["kt"] = p.kt;
  params["km"] = p.km;
  m.attr("PARAMS") = params;
  m.attr("TILT_LIMIT") = cfg.outer.tilt_limit;
  m.attr("THRUST_FLOOR") = cfg.outer.thrust_floor;
  m.attr("POSITION_ERROR_BOUND") = cfg.position_error_bound;
  m.attr("YAW_ERROR_BOUND") = cfg.yaw_error_bound;
  m.attr("SCENARIOS") = scenario_names();
}
