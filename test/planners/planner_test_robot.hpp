// The Ethon robot (config/ethon.yaml) for the planner tests.
#pragma once

#include "support/ethon.hpp"
