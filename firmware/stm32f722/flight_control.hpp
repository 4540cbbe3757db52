#pragma once
// The 1 kHz control step of the example, as one function: MPU-9250 sample in, four rotor
// speeds out (the ESC stage, esc_output.hpp, turns them into its protocol's words). Everything
// quadftc does per step happens inside step(), which the linker script places in ITCM RAM
// with the rest of quadftc's code.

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
  float speed_rpm[4];             ///< rotor speeds, clamped to the rotor limits
  std::uint32_t status;           ///< quadftc::Status bits of every stage, OR-ed
  quadftc::Quat<float> attitude;  ///< filter estimate, body to NED
  float tilt_cos;                 ///< R33 of the attitude: 1 level, 0 on the side
  float fault_theta[4];           ///< FaultReport::theta: per-rotor loss of effectiveness, 0 healthy
  float fault_confidence[4];      ///< FaultReport::confidence, in [0, 1]
  std::uint8_t fault_detected;    ///< FaultReport::detected: bit s = rotor s + 1 detected
  std::uint8_t fault_complete_loss;  ///< FaultReport::complete_loss
  bool authority_exceeded;        ///< FaultReport::authority_exceeded
  StageCycles cycles;
};

/// Builds the controller from the presets; the filter starts level.
void init() noexcept;

/// AttitudeLoop::status(): Status::ok unless a stage rejected its configuration.
[[nodiscard]] std::uint32_t loop_status() noexcept;

/// The lowest rotor speed (the idle of the arming ramp).
[[nodiscard]] float idle_speed_rpm() noexcept;

/// Clears the controller's memory (estimates, integrators); called when the vehicle arms,
/// since nothing the adaptation learned while the motors were stopped is true.
void reset_controller() noexcept;

/// One control step from one raw IMU sample. Runs in the timer interrupt.
[[nodiscard]] Output step(const mpu9250::RawSample& raw) noexcept;

}  // namespace flight_control
