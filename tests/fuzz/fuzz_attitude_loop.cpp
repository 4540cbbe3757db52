// libFuzzer target: quadftc::AttitudeLoop (attitude_loop.hpp) over sequences of arbitrary
// IMU samples (6- and 9-axis), dt, setpoints, altitude inputs, direct-state steps and
// resets, for the adaptive, nominal and PID laws with the paper or tuned presets, and an
// arbitrary gyro range (so clipped samples and the missed-rotation path are exercised).
// Properties after every step: every StepResult field finite; rotor speeds within the
// limits; pulse widths and timer ticks within the configured range; squared speeds within
// the allocator's limits; theta_hat in [0, 0.9]; the filter's attitude unit to 1e-5.

#include <cstddef>
#include <cstdint>

#include "fuzz_input.hpp"
#include "quadftc/adaptive_ftc.hpp"
#include "quadftc/attitude_loop.hpp"
#include "quadftc/backstepping.hpp"
#include "quadftc/mixer.hpp"
#include "quadftc/pid.hpp"
#include "quadftc/presets.hpp"

namespace {

using quadftc::fuzz::Input;

template <typename Scalar, class Controller>
void fly(Input& in, const Controller& controller) {
  const quadftc::VehicleParams<Scalar> v = quadftc::presets::paper_testbed<Scalar>();
  const quadftc::RotorOutput<Scalar> out(quadftc::presets::paper_pwm<Scalar>(), v);
  const quadftc::AllocatorParams<Scalar> ap = quadftc::allocator_params(v);
  quadftc::AttitudeLoop<Scalar, Controller> loop(controller, ap, out, {}, in.scalar<Scalar>(Scalar(5), Scalar(40)));
  const Scalar p_lo = out.pulse_width_us(out.speed_min()), p_hi = out.pulse_width_us(out.speed_max());
  const std::uint32_t t_lo = out.compare_ticks(p_lo), t_hi = out.compare_ticks(p_hi);
  quadftc::Setpoint<Scalar> sp{quadftc::Quat<Scalar>::Identity(), Scalar(0)};

  for (int step = 0; step < 128 && !in.empty(); ++step) {
    const std::uint8_t op = in.byte();
    if ((op & 0x0FU) == 0U) sp.attitude = in.quat<Scalar>();
    if ((op & 0x1FU) == 1U) sp.position_z_m = in.scalar<Scalar>(Scalar(-20), Scalar(20));
    if ((op & 0x3FU) == 2U) (void)loop.reset(in.quat<Scalar>());
    if ((op & 0x3FU) == 3U) {  // a moving reference (feed-forward)
      sp.body_rate_rad_s = in.vec3<Scalar>(Scalar(-35), Scalar(35));
      sp.body_accel_rad_s2 = in.vec3<Scalar>(Scalar(-1000), Scalar(1000));
    }
    const Scalar dt = in.scalar<Scalar>(Scalar(5e-4), Scalar(2e-3));
    quadftc::StepResult<Scalar> r;
    if ((op & 0x30U) == 0x30U) {
      const quadftc::VehicleState<Scalar> x{in.quat<Scalar>(), in.vec3<Scalar>(Scalar(-35), Scalar(35)),
                                            in.scalar<Scalar>(Scalar(-20), Scalar(20)),
                                            in.scalar<Scalar>(Scalar(-5), Scalar(5))};
      r = loop.step_state(x, sp, dt);
    } else {
      quadftc::ImuSample<Scalar> imu;
      imu.gyro_rad_s = in.vec3<Scalar>(Scalar(-35), Scalar(35));
      imu.accel_mps2 = in.vec3<Scalar>(Scalar(-160), Scalar(160));
      imu.mag = in.vec3<Scalar>(Scalar(-60), Scalar(60));
      imu.has_mag = (op & 0x80U) != 0U;
      imu.has_linear_accel = (op & 0x40U) != 0U;
      if (imu.has_linear_accel) imu.linear_accel_ned = in.vec3<Scalar>(Scalar(-160), Scalar(160));
      const Scalar pz = in.scalar<Scalar>(Scalar(-20), Scalar(20));
      const Scalar vz = in.scalar<Scalar>(Scalar(-5), Scalar(5));
      if ((op & 0x08U) != 0U) {  // ESC telemetry, in or out of the rotor range
        r = loop.step_measured(imu, in.vec4<Scalar>(Scalar(-2000), Scalar(30000)), sp, dt, pz, vz);
      } else {
        r = loop.step(imu, sp, dt, pz, vz);
      }
    }
    QUADFTC_FUZZ_CHECK(quadftc::fuzz::finite(r.omega_sq) && quadftc::fuzz::finite(r.speed));
    QUADFTC_FUZZ_CHECK(quadftc::fuzz::finite(r.pulse_width_us) && quadftc::fuzz::finite(r.wrench));
    QUADFTC_FUZZ_CHECK(quadftc::all_finite(r.attitude));
    QUADFTC_FUZZ_CHECK(quadftc::fuzz::finite(r.theta_rho_hat) && quadftc::fuzz::finite(r.theta_kappa_hat));
    QUADFTC_FUZZ_CHECK((r.omega_sq.array() >= ap.omega_sq_min).all() && (r.omega_sq.array() <= ap.omega_sq_max).all());
    for (int s = 0; s < 4; ++s) {
      QUADFTC_FUZZ_CHECK(r.speed(s) >= out.speed_min() && r.speed(s) <= out.speed_max());
      QUADFTC_FUZZ_CHECK(r.pulse_width_us(s) >= p_lo && r.pulse_width_us(s) <= p_hi);
      const std::uint32_t t = r.compare_ticks[static_cast<std::size_t>(s)];
      QUADFTC_FUZZ_CHECK(t >= t_lo && t <= t_hi);
    }
    QUADFTC_FUZZ_CHECK((r.theta_rho_hat.array() >= Scalar(0)).all() && (r.theta_rho_hat.array() <= Scalar(0.9)).all());
    QUADFTC_FUZZ_CHECK((r.theta_kappa_hat.array() >= Scalar(0)).all() &&
                       (r.theta_kappa_hat.array() <= Scalar(0.9)).all());
    QUADFTC_FUZZ_CHECK(quadftc::fuzz::unit(loop.filter().attitude()));
  }
}

template <typename Scalar>
void run(Input& in) {
  const quadftc::VehicleParams<Scalar> v = quadftc::presets::paper_testbed<Scalar>();
  const quadftc::Mat4<Scalar> mixer = quadftc::plus_mixer(v);
  const bool paper = in.flag();
  quadftc::BacksteppingOptions<Scalar> o;
  o.mode = in.flag() ? quadftc::ControlMode::attitude : quadftc::ControlMode::altitude_attitude;
  o.switching = in.flag() ? quadftc::HemisphereSwitching::shortest : quadftc::HemisphereSwitching::hysteresis;
  const quadftc::BacksteppingGains<Scalar> g =
      paper ? quadftc::presets::paper_gains<Scalar>() : quadftc::presets::tuned_gains<Scalar>();
  switch (in.byte() % 3U) {
    case 0:
      fly<Scalar>(in, quadftc::AdaptiveFtc<Scalar>(v, g,
                                                   paper ? quadftc::presets::paper_adaptation<Scalar>()
                                                         : quadftc::presets::tuned_adaptation<Scalar>(),
                                                   mixer, o));
      break;
    case 1:
      fly<Scalar>(in, quadftc::NominalBackstepping<Scalar>(v, g, mixer, o));
      break;
    default:
      fly<Scalar>(in, quadftc::PidAttitude<Scalar>(v, quadftc::presets::tuned_pid<Scalar>(), mixer, o));
      break;
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  Input a(data, size);
  run<float>(a);
  Input b(data, size);
  run<double>(b);
  return 0;
}
