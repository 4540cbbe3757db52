// The control step: Madgwick -> adaptive backstepping law -> allocation with the estimated
// effectiveness -> adaptation from the applied squared speeds -> rotor output.
//
// The state is one quadftc::AttitudeLoop. Its step() is the single call a firmware needs;
// this example passes it a stage hook that reads the DWT cycle counter after each stage
// (filter, law, allocation, adaptation, output). Define FLIGHT_CONTROL_ONE_CALL to call
// loop.step() without the hook and time the whole step only.
//
// Sensor to body axes: this board mounts the MPU-9250 with its x forward, y left, z up, so
// FRD = (x, -y, -z) for both gyro and accelerometer. Change body_from_chip() for another
// mounting. At rest and level the accelerometer then reads (0, 0, -g) in FRD, the NED
// convention the filter expects.

#include "flight_control.hpp"

#include "board.hpp"
#include "quadftc/adaptive_ftc.hpp"
#include "quadftc/allocation.hpp"
#include "quadftc/attitude_loop.hpp"
#include "quadftc/madgwick.hpp"
#include "quadftc/mixer.hpp"
#include "quadftc/presets.hpp"
#include "quadftc/quaternion.hpp"
#include "quadftc/rotor_output.hpp"

namespace flight_control {

namespace {

using quadftc::Vec3;

constexpr float dt_s = 1.0f / static_cast<float>(rate_hz);
constexpr float gyro_rad_s_per_lsb = quadftc::Constants<float>::deg_to_rad() / mpu9250::gyro_lsb_per_dps;
constexpr float accel_mps2_per_lsb = quadftc::Constants<float>::standard_gravity() / mpu9250::accel_lsb_per_g;
// Full scale of the gyro as configured (32767 LSB at 16.4 LSB per deg/s): the loop flags
// clipped samples and adds back the rotation they hid (quadftc/gyro_clip.hpp).
constexpr float gyro_range_rad_s = 32767.0f * gyro_rad_s_per_lsb;

const quadftc::VehicleParams<float> vehicle = quadftc::presets::paper_testbed<float>();

// The whole controller state lives in DTCM (.bss, built by the static constructors before
// firmware_main), never on the heap.
// FW_FAULT_ESTIMATOR=0 builds the paper's pipeline alone (quadftc::Estimation::none): no
// FaultEstimator state or code, and the fault fields of Output stay at the healthy report.
#if defined(FW_FAULT_ESTIMATOR) && FW_FAULT_ESTIMATOR == 0
constexpr quadftc::Estimation estimation = quadftc::Estimation::none;
#else
constexpr quadftc::Estimation estimation = quadftc::Estimation::fault_estimator;
#endif
using Controller = quadftc::AdaptiveFtc<float, estimation>;
using Loop = quadftc::AttitudeLoop<float, Controller>;
Loop loop(Controller(vehicle, quadftc::presets::tuned_gains<float>(), quadftc::presets::tuned_adaptation<float>(),
                     quadftc::plus_mixer<float>(vehicle)),
          quadftc::allocator_params<float>(vehicle),
          quadftc::RotorOutput<float>(quadftc::presets::paper_pwm<float>(), vehicle), {}, gyro_range_rad_s);

// Attitude-loop mode (Section 4): hold level; altitude is not fed back.
const quadftc::Setpoint<float> level{quadftc::Quat<float>::Identity(), 0.0f};

Vec3<float> body_from_chip(const std::int16_t (&v)[3], float scale) noexcept {
  return Vec3<float>(scale * static_cast<float>(v[0]), -scale * static_cast<float>(v[1]),
                     -scale * static_cast<float>(v[2]));
}

}  // namespace

void init() noexcept { static_cast<void>(loop.reset()); }

std::uint32_t loop_status() noexcept { return quadftc::bits(loop.status()); }

float idle_speed_rpm() noexcept { return vehicle.rotor_speed_min; }

void reset_controller() noexcept { loop.controller().reset(); }

[[gnu::section(".itcm_text.flight_control_step")]] Output step(const mpu9250::RawSample& raw) noexcept {
  Output out{};
  const Vec3<float> gyro = body_from_chip(raw.gyro, gyro_rad_s_per_lsb);
  const Vec3<float> accel = body_from_chip(raw.accel, accel_mps2_per_lsb);
  const quadftc::ImuSample<float> imu{gyro, accel, Vec3<float>::Zero(), false};

#ifdef FLIGHT_CONTROL_ONE_CALL
  const std::uint32_t t0 = board::cycles();
  const quadftc::StepResult<float> r = loop.step(imu, level, dt_s);
  out.cycles.filter = board::cycles() - t0;  // the whole step
#else
  // The same call with a stage hook that reads the DWT cycle counter after each stage.
  StageCycles& c = out.cycles;
  std::uint32_t t = board::cycles();
  const auto lap = [&c, &t](quadftc::Stage stage) noexcept {
    const std::uint32_t now = board::cycles();
    const std::uint32_t elapsed = now - t;
    t = now;
    switch (stage) {
      case quadftc::Stage::filter: c.filter = elapsed; break;
      case quadftc::Stage::law: c.law = elapsed; break;
      case quadftc::Stage::allocation: c.allocation = elapsed; break;
      case quadftc::Stage::adaptation: c.adaptation = elapsed; break;
      case quadftc::Stage::output: c.output = elapsed; break;
    }
  };
  const quadftc::StepResult<float> r = loop.step(imu, level, dt_s, 0.0f, 0.0f, lap);
#endif

  for (int s = 0; s < 4; ++s) out.speed_rpm[s] = r.speed(s);
  out.attitude = loop.filter().attitude();
  out.tilt_cos = quadftc::r33(out.attitude);
  out.status = quadftc::bits(r.status);
  for (int s = 0; s < 4; ++s) {
    out.fault_theta[s] = r.fault.theta(s);
    out.fault_confidence[s] = r.fault.confidence(s);
  }
  out.fault_detected = r.fault.detected;
  out.fault_complete_loss = r.fault.complete_loss;
  out.authority_exceeded = r.fault.authority_exceeded;
  return out;
}

}  // namespace flight_control
