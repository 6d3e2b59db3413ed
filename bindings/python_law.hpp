// A control law written in Python, flown by the C++ simulator as a full-state law.
//
// The Python class is instantiated once per run (cls(gains), gains a float64 array)
// and its update(t, state, reference) is called once per control step, with the GIL
// taken for that call only. A failure (an exception, a wrong shape, a non-finite
// value) stops the run with PythonLawError, which the bindings raise as
// pyquad.ControllerError (a ValueError) naming the law, the time and the value.
#pragma once

#include <pybind11/pybind11.h>

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "control/controller.hpp"

namespace quadbench::py_law {

namespace py = pybind11;

// The validated description of a Python law class: its label, parameter spec and
// the class itself. Shared by every PythonLaw built from it.
struct PythonLawSpec {
  std::string label;
  ParamSpec spec;
  py::object cls;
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
