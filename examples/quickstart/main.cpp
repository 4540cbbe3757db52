// quadftc in a few lines: build the 1 kHz attitude loop of the paper's testbed from the
// presets and run it on IMU samples. The same code, with float and the MCU's drivers
// around it, is the control step of firmware/stm32f722/.
//
// This program feeds the loop a level vehicle at rest for 0.1 s and prints the rotor
// commands: hover speed sqrt(m g / (4 rho)) on every rotor, about 12,040 rpm.

#include <quadftc/quadftc.hpp>

#include <cstdio>

int main() {
  using S = float;
  namespace q = quadftc;

  const q::VehicleParams<S> vehicle = q::presets::paper_testbed<S>();  // Table 1
  const q::AdaptiveFtc<S> controller(vehicle, q::presets::tuned_gains<S>(), q::presets::tuned_adaptation<S>(),
                                     q::plus_mixer<S>(vehicle));  // eqs. (28)-(34), "+" frame
  q::AttitudeLoop<S, q::AdaptiveFtc<S>> loop(controller, q::allocator_params<S>(vehicle),
                                             q::RotorOutput<S>(q::presets::paper_pwm<S>(), vehicle));

  const q::Setpoint<S> level{q::Quat<S>::Identity(), S(0)};
  // Level and at rest: no rotation, specific force (0, 0, -g) in FRD.
  const q::ImuSample<S> imu{q::Vec3<S>::Zero(), q::Vec3<S>(S(0), S(0), -vehicle.gravity_mps2), q::Vec3<S>::Zero(),
                            false};
  q::StepResult<S> r{};
  for (int k = 0; k < 100; ++k) r = loop.step(imu, level, S(1e-3));  // 1 kHz

  std::printf("rotor speed [rpm]: %.0f %.0f %.0f %.0f\n", static_cast<double>(r.speed(0)),
              static_cast<double>(r.speed(1)), static_cast<double>(r.speed(2)), static_cast<double>(r.speed(3)));
  std::printf("pulse width [us]:  %.3f %.3f %.3f %.3f (eq. 35)\n", static_cast<double>(r.pulse_width_us(0)),
              static_cast<double>(r.pulse_width_us(1)), static_cast<double>(r.pulse_width_us(2)),
              static_cast<double>(r.pulse_width_us(3)));
  std::printf("status bits: 0x%08x\n", static_cast<unsigned>(q::bits(r.status)));
  return q::is_ok(r.status) ? 0 : 1;
}
