// The lqr law's design (cpp/control/lqr.hpp), for the Python tests that check its Riccati
// solution against SciPy's.
#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include "control/lqr.hpp"

namespace py = pybind11;
using namespace quadbench;

void bind_lqr(py::module_& m) {
  m.def(
      "lqr_design",
      [](const std::vector<double>& gains, double dt) {
        const LqrDesign d = lqr_design(gains, QuadParams(), dt);
        py::dict out;
        out["A"] = Eigen::MatrixXd(d.model.A);
        out["B"] = Eigen::MatrixXd(d.model.B);
        out["Q"] = Eigen::MatrixXd(d.weights.Q);
        out["R"] = Eigen::MatrixXd(d.weights.R);
        out["K"] = Eigen::MatrixXd(d.K);
        out["P"] = Eigen::MatrixXd(d.P);
        out["iterations"] = d.iterations;
        out["residual"] = d.residual;
        out["spectral_radius"] = d.spectral_radius;
        return out;
      },
      py::arg("gains"), py::arg("dt") = 0.001,
      "The lqr law's design for log10 weights `gains` (param_spec('lqr') order) on the nominal "
      "model at control step dt: the discrete error model A (12 x 12) and B (12 x 4), the "
      "weights Q and R, the gain K (4 x 12, U = U_ff - K dx) and the DARE's solution P, as "
      "numpy arrays, with the doubling's iterations, the relative residual and the closed "
      "loop's spectral radius. Raises ValueError for bad gains or dt.");
}
