// Every lane law of cpp/batch/lanes/list.hpp, for the kernel (kernel.hpp). Included only by
// kernel_*.cpp.
#pragma once

#include "batch/lanes/axis.hpp"  // pid, bsc, ibsc, smc, ismc
#include "batch/lanes/cascade.hpp"
#include "batch/lanes/geo.hpp"
#include "batch/lanes/indi.hpp"
#include "batch/lanes/list.hpp"
#include "batch/lanes/lqr.hpp"
