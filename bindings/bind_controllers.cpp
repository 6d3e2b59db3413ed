// Controller names, the registry and parameter specifications (Table 2), and the
// wrappers for laws written in Python and laws in C++ plugins.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include "control/registry.hpp"
#include "plugin_law.hpp"
#include "python_law.hpp"

namespace py = pybind11;
using namespace quadbench;

namespace {

py::dict spec_dict(const ParamSpec& s) {
  py::dict d;
  d["controller"] = s.controller;
  d["symbols"] = s.symbols;
  d["axis_symbols"] = s.axis_symbols;
  d["names"] = s.names;
  d["lower"] = py::array_t<double>(s.lower.size(), s.lower.data());
  d["upper"] = py::array_t<double>(s.upper.size(), s.upper.data());
  d["description"] = s.describe();
  return d;
}

}  // namespace

void bind_controllers(py::module_& m) {
  m.def("controller_names", &controller_names,
        "The registered controllers: the paper's five (pid, bsc, ibsc, smc, ismc), then geo.");
  m.def(
      "controller_info",
      [] {
        py::list out;
        for (const ControllerEntry& e : controller_entries()) {
          py::dict d;
          d["name"] = e.name;
          d["description"] = e.description;
          d["beyond_paper"] = e.beyond_paper;
          out.append(d);
        }
        return out;
      },
      "One dict per registered controller: name, description, beyond_paper.");
  m.def(
      "param_spec", [](const std::string& controller) { return spec_dict(param_spec(controller)); },
      py::arg("controller"),
      "Names ('axis.symbol', axis-major x, y, z, phi, theta, psi) and Table 2 bounds of a "
      "controller's parameters; symbols (distinct, in order), axis_symbols (per axis) and "
      "description. Raises ValueError for an unknown controller.");
  py_law::bind(m);
  m.def(
      "python_param_spec",
      [](const py_law::PythonLawSpec& def) { return spec_dict(def.spec); }, py::arg("controller"),
      "param_spec of a PythonController.");
  plugin_law::bind(m);
  m.def(
      "python_param_spec",
      [](const plugin_law::PluginLawSpec& def) { return spec_dict(def.spec); },
      py::arg("controller"), "param_spec of a PluginController.");
}
