#include "python_law.hpp"

#include <pybind11/numpy.h>
#include <pybind11/stl.h>

#include <algorithm>
#include <cmath>
#include <limits>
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

const char* const kNames[] = {"U1", "U2", "U3", "U4", "phi_d", "theta_d"};

// The index of v's first non-finite value among n, or -1.
int first_non_finite(const double* v, int n) {
  for (int i = 0; i < n; ++i)
    if (!std::isfinite(v[i])) return i;
  return -1;
}

// A law's checked output: U1..U4, and phi_d, theta_d when n is 6.
ControlOutput output_of(const double* v, int n, const ControlInput& in, const ControlContext& ctx) {
  ControlOutput out;
  out.U = Inputs(v[0], v[1], v[2], v[3]);
  if (n == 6) {
    out.phi_d = v[4];
    out.theta_d = v[5];
  } else {
    // No commanded attitude: the ITSE uses the reference's own, Eq. 10 applied to its
    // acceleration (tilt-limited), as if the position laws gave ux, uy, uz = acc_d.
    const AttitudeCommand cmd =
        attitude_command(in.ref.acc[0], in.ref.acc[1], in.ref.acc[2], in.ref.psi, ctx.params,
                         ctx.outer);
    out.phi_d = cmd.phi;
    out.theta_d = cmd.theta;
  }
  return out;
}

// The 3 x 4 reference array of a Python law, row-major: rows value, first and second
// derivative; columns x, y, z, psi.
void fill_reference(const ReferenceSample& ref, double* r) {
  for (int i = 0; i < 3; ++i) {
    r[i] = ref.pos[i];
    r[4 + i] = ref.vel[i];
    r[8 + i] = ref.acc[i];
  }
  r[3] = ref.psi;
  r[7] = ref.dpsi;
  r[11] = ref.ddpsi;
}

// A compiled law's run: its native step over plain buffers; no GIL, no Python object.
class CompiledRun final : public ControlRun {
 public:
  CompiledRun(std::shared_ptr<const PythonLawSpec> def, const std::vector<double>& gains,
              const ControlContext& ctx)
      : def_(std::move(def)), gains_(gains), memory_(def_->memory_size, 0.0), ctx_(ctx) {}

  ControlOutput step(const ControlInput& in) override {
    double state[12], ref[12];  // copies: the law may write into its arrays
    std::copy(in.state.data(), in.state.data() + 12, state);
    fill_reference(in.ref, ref);
    double out[6];
    std::fill(out, out + 6, std::numeric_limits<double>::quiet_NaN());
    const std::int32_t raised =
        def_->step(in.t, state, ref, gains_.data(), static_cast<std::int64_t>(gains_.size()),
                   memory_.data(), static_cast<std::int64_t>(memory_.size()), out);
    if (raised)
      throw PythonLawError(at(def_->label, in.t) +
                               "step raised an exception in compiled code (run the law "
                               "interpreted, pyquad.jit.interpreted, to see it)",
                           std::nullopt);
    const int n = def_->outputs;
    const int bad = first_non_finite(out, n);
    if (bad >= 0) {
      std::ostringstream msg;
      msg << at(def_->label, in.t) << "step wrote " << kNames[bad] << " = " << out[bad]
          << " (not finite; a slot it does not write stays nan) in out = [";
      for (int i = 0; i < n; ++i) msg << (i ? ", " : "") << out[i];
      msg << "]";
      throw PythonLawError(msg.str(), std::nullopt);
    }
    return output_of(out, n, in, ctx_);
  }

 private:
  std::shared_ptr<const PythonLawSpec> def_;
  std::vector<double> gains_, memory_;
  ControlContext ctx_;
};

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
      fill_reference(in.ref, ref.mutable_data());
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
    const int bad = first_non_finite(a.data(), static_cast<int>(a.size()));
    if (bad >= 0) {
      std::ostringstream msg;
      msg << at(def_->label, in.t) << "update returned " << kNames[bad] << " = " << a.data()[bad]
          << " (not finite) in " << repr_short(result);
      throw PythonLawError(msg.str(), std::nullopt);
    }
    return output_of(a.data(), static_cast<int>(a.size()), in, ctx_);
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
  if (def_->step) return std::make_unique<CompiledRun>(def_, gains_, ctx);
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
      "once per run as cls(gains). Built by pyquad.controllers, which validates the class. "
      "A compiled law (pyquad.jit) gives step_address, the address of its native step "
      "int32(double t, double* state, double* reference, double* gains, int64 n_gains, "
      "double* memory, int64 n_memory, double* out), called with no GIL; cls then only "
      "keeps its code alive. memory_size: doubles of memory, zeroed per run; outputs: 4 or 6.")
      .def(py::init([](std::string label, std::vector<std::string> names,
                       std::vector<double> lower, std::vector<double> upper, py::object cls,
                       std::uintptr_t step_address, int memory_size, int outputs) {
             if (!step_address && !PyCallable_Check(cls.ptr()))
               throw std::invalid_argument("controller '" + label + "': cls is not callable");
             if (memory_size < 0 || memory_size > 1000000)
               throw std::invalid_argument("controller '" + label + "': memory_size " +
                                           std::to_string(memory_size) +
                                           " is not allowed; allowed: 0 to 1000000");
             if (outputs != 4 && outputs != 6)
               throw std::invalid_argument("controller '" + label + "': outputs " +
                                           std::to_string(outputs) +
                                           " is not allowed; allowed: 4 or 6");
             auto def = std::make_shared<PythonLawSpec>();
             def->spec = spec_from_names(label, std::move(names), std::move(lower),
                                         std::move(upper));
             def->label = std::move(label);
             def->cls = std::move(cls);
             def->step = reinterpret_cast<CompiledStep>(step_address);
             def->memory_size = memory_size;
             def->outputs = outputs;
             return def;
           }),
           py::arg("label"), py::arg("names"), py::arg("lower"), py::arg("upper"), py::arg("cls"),
           py::arg("step_address") = 0, py::arg("memory_size") = 0, py::arg("outputs") = 4)
      .def_property_readonly("label", [](const PythonLawSpec& d) { return d.label; })
      .def_property_readonly("cls", [](const PythonLawSpec& d) { return d.cls; })
      .def_property_readonly("compiled", [](const PythonLawSpec& d) { return d.step != nullptr; })
      .def("__repr__", [](const PythonLawSpec& d) {
        return "PythonController('" + d.label + "', " + std::to_string(d.spec.size()) +
               " parameters)";
      });
}

}  // namespace quadbench::py_law
