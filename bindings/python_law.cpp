#include "python_law.hpp"

#include <pybind11/numpy.h>
#include <pybind11/stl.h>

#include <cmath>
#include <sstream>

namespace quadbench::py_law {

namespace {

py::handle controller_error_type;

std::string at(const std::string& label, double t) {
  std::ostringstream s;
  s << "controller '" << label << "' at t = " << t << " s: ";
  return s.str();
}

// "TypeError: message" of a caught Python exception (no traceback).
std::string describe(const py::error_already_set& e) {
  std::string type = "Exception";
  if (e.type()) type = py::str(e.type().attr("__name__")).cast<std::string>();
  const std::string msg = e.value() ? py::str(e.value()).cast<std::string>() : std::string();
  return msg.empty() ? type : type + ": " + msg;
}

std::string repr_short(const py::handle& obj) {
  std::string r = py::repr(obj).cast<std::string>();
  return r.size() > 200 ? r.substr(0, 200) + "..." : r;
}

class PythonRun final : public ControlRun {
 public:
  PythonRun(std::shared_ptr<const PythonLawSpec> def, py::object instance, py::object update,
            const ControlContext& ctx)
      : def_(std::move(def)),
        instance_(std::move(instance)),
        update_(std::move(update)),
        ctx_(ctx) {}

  ~PythonRun() override {
    // The run may end with the GIL released (inside simulate): drop the references with it held.
    py::gil_scoped_acquire gil;
    update_ = py::object();
    instance_ = py::object();
  }

  ControlOutput step(const ControlInput& in) override {
    py::gil_scoped_acquire gil;
    py::object result;
    try {
      py::array_t<double> state(12, in.state.data());
      py::array_t<double> ref({3, 4});
      auto r = ref.mutable_unchecked<2>();
      for (int i = 0; i < 3; ++i) {
        r(0, i) = in.ref.pos[i];
        r(1, i) = in.ref.vel[i];
        r(2, i) = in.ref.acc[i];
      }
      r(0, 3) = in.ref.psi;
      r(1, 3) = in.ref.dpsi;
      r(2, 3) = in.ref.ddpsi;
      result = update_(in.t, std::move(state), std::move(ref));
    } catch (py::error_already_set& e) {
      throw PythonLawError(at(def_->label, in.t) + "update raised " + describe(e), e);
    }
    return parse(result, in);
  }

 private:
  ControlOutput parse(const py::object& result, const ControlInput& in) const {
    using Arr = py::array_t<double, py::array::c_style | py::array::forcecast>;
    Arr a = Arr::ensure(result);
    if (!a) PyErr_Clear();
    if (!a || a.ndim() != 1 || (a.size() != 4 && a.size() != 6))
      throw PythonLawError(at(def_->label, in.t) +
                               "update must return 4 numbers (U1..U4) or 6 (U1..U4, phi_d, "
                               "theta_d), got " +
                               repr_short(result),
                           std::nullopt);
    static const char* kNames[] = {"U1", "U2", "U3", "U4", "phi_d", "theta_d"};
    const double* v = a.data();
    for (py::ssize_t i = 0; i < a.size(); ++i)
      if (!std::isfinite(v[i])) {
        std::ostringstream msg;
        msg << at(def_->label, in.t) << "update returned " << kNames[i] << " = " << v[i]
            << " (not finite) in " << repr_short(result);
        throw PythonLawError(msg.str(), std::nullopt);
      }
    ControlOutput out;
    out.U = Inputs(v[0], v[1], v[2], v[3]);
    if (a.size() == 6) {
      out.phi_d = v[4];
      out.theta_d = v[5];
    } else {
      // No commanded attitude: the ITSE uses the reference's own, Eq. 10 applied to its
      // acceleration (tilt-limited), as if the position laws gave ux, uy, uz = acc_d.
      const AttitudeCommand cmd = attitude_command(in.ref.acc[0], in.ref.acc[1], in.ref.acc[2],
                                                   in.ref.psi, ctx_.params, ctx_.outer);
      out.phi_d = cmd.phi;
      out.theta_d = cmd.theta;
    }
    return out;
  }

  std::shared_ptr<const PythonLawSpec> def_;
  py::object instance_, update_;
  ControlContext ctx_;
};

}  // namespace

PythonLaw::PythonLaw(std::shared_ptr<const PythonLawSpec> def, std::vector<double> gains)
    : def_(std::move(def)), gains_(std::move(gains)) {
  check_gains(def_->spec, gains_);
}

std::unique_ptr<ControlRun> PythonLaw::start(const ControlContext& ctx) const {
  py::gil_scoped_acquire gil;
  try {
    py::object instance = def_->cls(py::array_t<double>(gains_.size(), gains_.data()));
    py::object update = instance.attr("update");
    return std::make_unique<PythonRun>(def_, std::move(instance), std::move(update), ctx);
  } catch (py::error_already_set& e) {
    throw PythonLawError("controller '" + def_->label + "': creating it (" + def_->label +
                             "(gains)) raised " + describe(e),
                         e);
  }
}

void set_error(PythonLawError& e) {
  if (e.cause && !e.cause->matches(PyExc_Exception)) {
    e.cause->restore();  // KeyboardInterrupt, SystemExit: as raised
  } else if (e.cause) {
    py::raise_from(*e.cause, controller_error_type.ptr(), e.what());
  } else {
    PyErr_SetString(controller_error_type.ptr(), e.what());
  }
}

void bind(py::module_& m) {
  // Translates a plain ControllerError; PythonLawError is handled by the translator below,
  // registered later and therefore tried first.
  auto& exc = py::register_exception<ControllerError>(m, "ControllerError", PyExc_ValueError);
  controller_error_type = exc;
  exc.attr("__doc__") =
      "A controller could not go on: a Python law raised, returned the wrong shape or a "
      "non-finite value. A ValueError.";
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (PythonLawError& e) {
      set_error(e);
    }
  });

  py::class_<PythonLawSpec, std::shared_ptr<PythonLawSpec>>(
      m, "PythonController",
      "A control law written in Python: a class with update(t, state, reference), instantiated "
      "once per run as cls(gains). Built by pyquad.controllers, which validates the class.")
      .def(py::init([](std::string label, std::vector<std::string> names,
                       std::vector<double> lower, std::vector<double> upper, py::object cls) {
             if (!PyCallable_Check(cls.ptr()))
               throw std::invalid_argument("controller '" + label + "': cls is not callable");
             auto def = std::make_shared<PythonLawSpec>();
             def->spec = spec_from_names(label, std::move(names), std::move(lower),
                                         std::move(upper));
             def->label = std::move(label);
             def->cls = std::move(cls);
             return def;
           }),
           py::arg("label"), py::arg("names"), py::arg("lower"), py::arg("upper"), py::arg("cls"))
      .def_property_readonly("label", [](const PythonLawSpec& d) { return d.label; })
      .def_property_readonly("cls", [](const PythonLawSpec& d) { return d.cls; })
      .def("__repr__", [](const PythonLawSpec& d) {
        return "PythonController('" + d.label + "', " + std::to_string(d.spec.size()) +
               " parameters)";
      });
}

}  // namespace quadbench::py_law
