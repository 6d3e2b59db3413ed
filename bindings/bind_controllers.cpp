// Controller names and parameter specifications (Table 2).
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include "control/registry.hpp"

namespace py = pybind11;
using namespace quadbench;

void bind_controllers(py::module_& m) {
  m.def("controller_names", &controller_names,
        "The five controllers, in the paper's order: pid, bsc, ibsc, smc, ismc.");
  m.def(
      "param_spec",
      [](const std::string& controller) {
        const ParamSpec& s = param_spec(controller);
        py::dict d;
        d["controller"] = s.controller;
        d["symbols"] = s.symbols;
        d["names"] = s.names;
        d["lower"] = py::array_t<double>(s.lower.size(), s.lower.data());
        d["upper"] = py::array_t<double>(s.upper.size(), s.upper.data());
        return d;
      },
      py::arg("controller"),
      "Names ('axis.symbol', axis-major x, y, z, phi, theta, psi) and Table 2 bounds of a "
      "controller's parameters. Raises ValueError for an unknown controller.");
}
