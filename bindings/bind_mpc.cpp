// The mpc law's own QP solver (cpp/control/qp.hpp), for the tests that check it against
// OSQP (tests/python/test_qp.py).
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <stdexcept>
#include <string>

#include "control/qp.hpp"

namespace py = pybind11;
using namespace quadbench;

namespace {

using Array = py::array_t<double, py::array::c_style | py::array::forcecast>;

Eigen::MatrixXd matrix(const Array& a, const char* name) {
  if (a.ndim() != 2) throw std::invalid_argument(std::string(name) + ": a 2-D array expected");
  Eigen::MatrixXd M(a.shape(0), a.shape(1));
  auto r = a.unchecked<2>();
  for (py::ssize_t i = 0; i < a.shape(0); ++i)
    for (py::ssize_t j = 0; j < a.shape(1); ++j) M(i, j) = r(i, j);
  return M;
}

void check_vector(const Array& a, py::ssize_t size, const char* name) {
  if (a.ndim() != 1 || a.shape(0) != size)
    throw std::invalid_argument(std::string(name) + ": a 1-D array of " + std::to_string(size) +
                                " entries expected");
}

}  // namespace

void bind_mpc(py::module_& m) {
  m.def(
      "qp_solve",
      [](const Array& H, const Array& f, const Array& A, const Array& l, const Array& h,
         int iterations, double rho, double sigma, double alpha, int scaling,
         bool unconstrained_check) {
        qp::Settings s;
        s.iterations = iterations;
        s.rho = rho;
        s.sigma = sigma;
        s.alpha = alpha;
        s.scaling = scaling;
        s.unconstrained_check = unconstrained_check;
        const qp::QpMatrices q(matrix(H, "H"), matrix(A, "A"), s);
        check_vector(f, q.n(), "f");
        check_vector(l, q.m(), "l");
        check_vector(h, q.m(), "h");
        qp::QpWarm warm(q);
        py::array_t<double> u(q.n()), y(q.m());
        qp::solve(q, warm, f.data(), l.data(), h.data(), u.mutable_data(), y.mutable_data());
        return py::make_tuple(u, y);
      },
      py::arg("H"), py::arg("f"), py::arg("A"), py::arg("l"), py::arg("h"),
      py::arg("iterations") = qp::Settings().iterations, py::arg("rho") = qp::Settings().rho,
      py::arg("sigma") = qp::Settings().sigma, py::arg("alpha") = qp::Settings().alpha,
      py::arg("scaling") = qp::Settings().scaling,
      py::arg("unconstrained_check") = qp::Settings().unconstrained_check,
      "The mpc's QP solver (cpp/control/qp.hpp) from a cold start: minimise 1/2 u'Hu + f'u "
      "subject to l <= A u <= h (+-inf for a missing side) by OSQP's ADMM with fixed rho, "
      "sigma, alpha and a fixed number of iterations, on the Ruiz-scaled problem. Returns "
      "(u, y): the solution and the duals (OSQP's sign). ValueError for bad shapes or "
      "settings, or H not symmetric positive definite.");
}
