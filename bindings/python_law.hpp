// A control law written in Python, flown by the C++ simulator as a full-state law.
//
// A compiled law (PythonLawSpec::step set) runs its native step instead, never taking
// the GIL; its outputs get the same checks and errors.
//
// The Python class is instantiated once per run (cls(gains), gains a float64 array)
// and its update(t, state, reference) is called once per control step, with the GIL
// taken for that call only. A failure (an exception, a wrong shape, a non-finite
// value) stops the run with PythonLawError, which the bindings raise as
// pyquad.ControllerError (a ValueError) naming the law, the time and the value.
#pragma once

#include <pybind11/pybind11.h>

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "control/controller.hpp"

namespace quadbench::py_law {

namespace py = pybind11;

// A compiled law's native step (pyquad.jit builds it with numba.cfunc): called once per
// control step with no GIL and no Python frame. state (12), reference (12: the 3 x 4
// row-major array of PythonLaw), gains (n_gains), memory (n_memory, zeroed at the run's
// start, the law's own between steps) and out (6 slots: U1..U4, phi_d, theta_d; set to NaN
// before each call, so a slot the law does not write stops the run). Returns 0, or 1 when
// the law raised an exception (the compiled code catches it).
using CompiledStep = std::int32_t (*)(double t, const double* state, const double* reference,
                              const double* gains, std::int64_t n_gains, double* memory,
                              std::int64_t n_memory, double* out);

// The validated description of a Python law class: its label, parameter spec and
// the class itself. Shared by every PythonLaw built from it. A compiled law also has
// its native step (and keeps the object that owns its code alive in `cls`).
struct PythonLawSpec {
  std::string label;
  ParamSpec spec;
  py::object cls;
  CompiledStep step = nullptr;
  int memory_size = 0;
  int outputs = 4;  // 4: U1..U4; 6: and phi_d, theta_d
};

class PythonLaw final : public Controller {
 public:
  PythonLaw(std::shared_ptr<const PythonLawSpec> def, std::vector<double> gains);
  const ParamSpec& spec() const override { return def_->spec; }
  // Takes the GIL to instantiate the class; safe to call with it released.
  std::unique_ptr<ControlRun> start(const ControlContext& ctx) const override;

 private:
  std::shared_ptr<const PythonLawSpec> def_;
  std::vector<double> gains_;
};

// Thrown from a Python law's run; carries the Python exception when there was one.
class PythonLawError : public ControllerError {
 public:
  PythonLawError(const std::string& msg, std::optional<py::error_already_set> cause)
      : ControllerError(msg), cause(std::move(cause)) {}
  std::optional<py::error_already_set> cause;
};

// Registers pyquad._core.ControllerError and PythonController.
void bind(py::module_& m);

// Sets the Python error for a PythonLawError (the GIL must be held): ControllerError
// from the law's own exception, or the original exception for BaseExceptions that
// are not Exceptions (KeyboardInterrupt, SystemExit).
void set_error(PythonLawError& e);

}  // namespace quadbench::py_law
