#pragma once
// The 1 kHz control step of the example, as one function: MPU-9250 sample in, four ESC
// compare values out. Everything quadftc does per step happens inside step(), which the
// linker script places in ITCM RAM with the rest of quadftc's code.

#include <cstdint>

#include "mpu9250.hpp"
#include "quadftc/types.hpp"

namespace flight_control {

constexpr std::uint32_t rate_hz = 1000u;

/// DWT cycles of each stage of the last step.
struct StageCycles {
  std::uint32_t filter;      ///< Madgwick IMU update
  std::uint32_t law;         ///< control law -> wrench demand
  std::uint32_t allocation;  ///< wrench -> squared speeds within the rotor limits
  std::uint32_t adaptation;  ///< theta_hat update with projection, B_hat recomputed
  std::uint32_t output;      ///< squared speeds -> rpm -> eq. (35) pulse -> timer ticks
};

struct Output {
  std::uint32_t compare_ticks[4];  ///< TIM3 CCR1..CCR4 at 108 MHz
  std::uint32_t status;            ///< quadftc::Status bits of every stage, OR-ed
  quadftc::Quat<float> attitude;   ///< filter estimate, body to NED
  StageCycles cycles;
};

/// Builds the controller from the presets; the filter starts level.
void init() noexcept;

/// Compare value of the lowest rotor speed, for the outputs before the loop starts.
[[nodiscard]] std::uint32_t idle_ticks() noexcept;

/// One control step from one raw IMU sample. Runs in the timer interrupt.
[[nodiscard]] Output step(const mpu9250::RawSample& raw) noexcept;

}  // namespace flight_control
