// pyquad._core: the quadbench engine for Python.
#include <pybind11/pybind11.h>

namespace py = pybind11;

void bind_controllers(py::module_& m);
void bind_simulation(py::module_& m);
void bind_rows(py::module_& m);
void bind_lqr(py::module_& m);
void bind_mpc(py::module_& m);

PYBIND11_MODULE(_core, m) {
  m.doc() =
      "quadbench engine: plant (Eq. 1), RK4, the controllers of Sec. 3, geo and lqr, laws "
      "written in Python, ITSE (Eq. 68).";
  m.attr("__version__") = QUADBENCH_VERSION;
  bind_controllers(m);
  bind_simulation(m);
  bind_rows(m);
  bind_lqr(m);
  bind_mpc(m);
}
