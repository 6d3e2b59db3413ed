#include "batch/lane_consts.hpp"

#include "control/lqr.hpp"

namespace quadbench::batch {

std::vector<double> lane_constants(const std::string& name, const double* gains, std::size_t n,
                                   const QuadParams& model, double dt) {
  if (name == "lqr") {
    // lqr: its gain matrix K (4 x 12) for this row's model and step, row-major -
    // K(i, j) at i * 12 + j (lanes/lqr.hpp). lqr_design is what LqrController::start
    // designs for a model or step other than the nominal (and, deterministic, gives the
    // nominal's doubles for those), so the lanes feed back the scalar law's K.
    namespace em = error_model;
    const em::GainMatrix K = lqr_design(std::vector<double>(gains, gains + n), model, dt).K;
    std::vector<double> out(static_cast<std::size_t>(em::kInputs * em::kStates));
    for (int i = 0; i < em::kInputs; ++i)
      for (int j = 0; j < em::kStates; ++j) out[i * em::kStates + j] = K(i, j);
    return out;
  }
  return {};
}

}  // namespace quadbench::batch
