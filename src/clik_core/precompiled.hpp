// The headers every numeric unit parses, compiled once for all units (CMakeLists.txt,
// target_precompile_headers): Pinocchio's model, data and spatial algebra, and Eigen. Parsing
// them took about 11 s of CPU per unit; loading the precompiled form takes well under one.
#pragma once

#include "clik_core/common.hpp"
