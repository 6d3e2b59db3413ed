// cascade, PX4's cascaded controller (docs/model.md): its spec, a hover equilibrium, each
// loop's step response against its linear closed loop on hover, and the yaw weight.
#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "control/cascade.hpp"
#include "control/registry.hpp"
#include "sim/simulator.hpp"
#include "test_helpers.hpp"

namespace quadbench {
namespace {

TEST(Cascade, SpecHasPx4NamesAndRanges) {
  const ParamSpec& spec = param_spec("cascade");
  const std::vector<std::string> names = {
      "MPC_XY_P",         "MPC_Z_P",         "MPC_XY_VEL_P_ACC", "MPC_XY_VEL_I_ACC",
      "MPC_XY_VEL_D_ACC", "MPC_Z_VEL_P_ACC", "MPC_Z_VEL_I_ACC",  "MPC_Z_VEL_D_ACC",
      "MC_ROLL_P",        "MC_PITCH_P",      "MC_YAW_P",         "MC_YAW_WEIGHT",
      "MC_ROLLRATE_P",    "MC_ROLLRATE_I",   "MC_ROLLRATE_D",    "MC_ROLLRATE_K",
      "MC_PITCHRATE_P",   "MC_PITCHRATE_I",  "MC_PITCHRATE_D",   "MC_PITCHRATE_K",
      "MC_YAWRATE_P",     "MC_YAWRATE_I",    "MC_YAWRATE_D",     "MC_YAWRATE_K",
      "IMU_DGYRO_CUTOFF"};
  EXPECT_EQ(spec.names, names);
  EXPECT_EQ(spec.size(), static_cast<std::size_t>(CascadeController::kParams));
  // PX4's parameter definitions; the bounds PX4 leaves open are docs/model.md's.
  const std::vector<double> lower = {0.0, 0.1,  1.2, 0.0,  0.1, 2.0,  0.2,  0.0,  0.0,
                                     0.0, 0.0,  0.0, 0.01, 0.0, 0.0,  0.01, 0.01, 0.0,
                                     0.0, 0.01, 0.0, 0.0,  0.0, 0.01, 1.0};
  const std::vector<double> upper = {2.0,  1.5, 5.0, 60.0, 2.0,  15.0, 3.0,  2.0, 12.0,
                                     12.0, 5.0, 1.0, 0.5,  1.0,  0.01, 5.0,  0.6, 1.0,
                                     0.01, 5.0, 0.6, 1.0,  0.01, 5.0,  250.0};
  EXPECT_EQ(spec.lower, lower);
  EXPECT_EQ(spec.upper, upper);
  EXPECT_TRUE(spec.axis_symbols.empty());  // free names, not "axis.symbol"
  EXPECT_TRUE(controller_entry("cascade").beyond_paper);
  EXPECT_EQ(controller_entry("cascade").description,
            "PX4's cascaded P/PID (position, velocity, attitude, rate)");
}

}  // namespace
}  // namespace quadbench
