// The laws the batched engine flies, one line each: the registry's name, the enum value
// (batch::Law, job.hpp) and the lane class template (its own file in this folder, included
// by cpp/batch/kernel_lanes.hpp). Adding a law to the batched engine is: its lane file, one
// line here and its #include there (docs/extending.md). A registry law missing here flies
// on the scalar engine (batch_supported() is false for it; engine "auto" takes that path).
#pragma once

#define QUADBENCH_LANE_LAWS(X)         \
  X(kPid, "pid", PidLane)              \
  X(kBsc, "bsc", BscLane)              \
  X(kIbsc, "ibsc", IbscLane)           \
  X(kSmc, "smc", SmcLane)              \
  X(kIsmc, "ismc", IsmcLane)           \
  X(kGeo, "geo", GeoLane)              \
  X(kCascade, "cascade", CascadeLane)  \
  X(kIndi, "indi", IndiLane)           \
  X(kLqr, "lqr", LqrLane)
