#include "batch/lane_consts.hpp"

namespace quadbench::batch {

std::vector<double> lane_constants(const std::string& name, const double* gains, std::size_t n,
                                   const QuadParams& model, double dt) {
  (void)name;
  (void)gains;
  (void)n;
  (void)model;
  (void)dt;
  return {};
}

}  // namespace quadbench::batch
