// Constants a lane law needs that its scalar law derives from the gains when it is built
// (lqr's gain matrix K from the Riccati equation): computed here, outside the kernels (which
// see no Eigen and none of the engine, job.hpp), once per row, by the scalar law's own
// code - so both engines hold the same doubles - and handed to the lane's init
// (LawInit::consts, kernel_law_io.hpp).
#pragma once

#include <cstddef>
#include <string>
#include <vector>

#include "model/params.hpp"

namespace quadbench::batch {

// The constants of law `name` for one row: its gains (spec order, already checked), the
// model the law assumes and the control step. Empty for a law that needs none.
std::vector<double> lane_constants(const std::string& name, const double* gains, std::size_t n,
                                   const QuadParams& model, double dt);

}  // namespace quadbench::batch
