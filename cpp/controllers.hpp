// All five controllers, for the factory.
#pragma once

#include "pid.hpp"
#include "bsc.hpp"
#include "ibsc.hpp"
#include "smc.hpp"
#include "ismc.hpp"
