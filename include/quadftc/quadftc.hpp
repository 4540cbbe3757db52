#pragma once
/// @file quadftc.hpp
/// @brief Umbrella header: every public quadftc header.

#include "quadftc/adaptive_ftc.hpp"
#include "quadftc/allocation.hpp"
#include "quadftc/attitude_loop.hpp"
#include "quadftc/backstepping.hpp"
#include "quadftc/fault_estimator.hpp"
#include "quadftc/gyro_clip.hpp"
#include "quadftc/indi.hpp"
#include "quadftc/madgwick.hpp"
#include "quadftc/mixer.hpp"
#include "quadftc/params.hpp"
#include "quadftc/pid.hpp"
#include "quadftc/presets.hpp"
#include "quadftc/projection.hpp"
#include "quadftc/quaternion.hpp"
#include "quadftc/rotor_output.hpp"
#include "quadftc/status.hpp"
#include "quadftc/types.hpp"
