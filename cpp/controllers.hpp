// All five controllers, for the factory.
#pragma once

#include "bsc.hpp"
#include "ibsc.hpp"
#include "ismc.hpp"
#include "pid.hpp"
#include "smc.hpp"
