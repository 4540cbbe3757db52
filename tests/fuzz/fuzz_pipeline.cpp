// libFuzzer target: the whole firmware step (what AttitudeLoop wires) over sequences of
// arbitrary IMU samples, dt and setpoints: Madgwick -> law -> allocation -> adaptation ->
// rotor output, with the paper testbed, the "+" mixer, the tuned or paper presets and
// the adaptive, nominal or PID law. Properties after every step: attitude estimate unit
// to 1e-5; law output finite; squared speeds within the rotor limits; speeds in
// [speed_min, speed_max]; pulse widths and timer ticks within the configured range;
// theta_hat in Theta.

#include <cstddef>
#include <cstdint>

#include "fuzz_input.hpp"
#include "quadftc/adaptive_ftc.hpp"
#include "quadftc/allocation.hpp"
#include "quadftc/backstepping.hpp"
#include "quadftc/madgwick.hpp"
#include "quadftc/mixer.hpp"
#include "quadftc/pid.hpp"
#include "quadftc/presets.hpp"
#include "quadftc/rotor_output.hpp"

namespace {

using quadftc::fuzz::Input;

template <typename Scalar, class Controller>
void fly(Input& in, Controller& c, bool adaptive) {
  const quadftc::VehicleParams<Scalar> v = quadftc::presets::paper_testbed<Scalar>();
  const quadftc::Allocator<Scalar> alloc(quadftc::allocator_params(v));
  const quadftc::RotorOutput<Scalar> rotors(quadftc::presets::paper_pwm<Scalar>(), v);
  const Scalar p_lo = rotors.pulse_width_us(rotors.speed_min());
  const Scalar p_hi = rotors.pulse_width_us(rotors.speed_max());
  const std::uint32_t t_lo = rotors.compare_ticks(p_lo), t_hi = rotors.compare_ticks(p_hi);
  quadftc::MadgwickParams<Scalar> fp;
  fp.beta = Scalar(0.05);
  quadftc::Madgwick<Scalar> filter(fp);
  quadftc::Setpoint<Scalar> sp{quadftc::Quat<Scalar>::Identity(), Scalar(0)};
  Scalar pz = Scalar(0), vz = Scalar(0);

  for (int step = 0; step < 128 && !in.empty(); ++step) {
    const std::uint8_t op = in.byte();
    if ((op & 0x0FU) == 0U) sp.attitude = in.quat<Scalar>();
    if ((op & 0x3FU) == 1U) sp.position_z_m = in.scalar<Scalar>(Scalar(-20), Scalar(20));
    if ((op & 0x1FU) == 2U) {
      pz = in.scalar<Scalar>(Scalar(-20), Scalar(20));
      vz = in.scalar<Scalar>(Scalar(-5), Scalar(5));
    }
    const quadftc::Vec3<Scalar> gyro = in.vec3<Scalar>(Scalar(-35), Scalar(35));
    const quadftc::Vec3<Scalar> accel = in.vec3<Scalar>(Scalar(-160), Scalar(160));  // +-16 g
    const Scalar dt = in.scalar<Scalar>(Scalar(5e-4), Scalar(2e-3));
    const quadftc::Status fs = (op & 0x80U) != 0U
                                   ? filter.update_marg(gyro, accel, in.vec3<Scalar>(Scalar(-60), Scalar(60)), dt)
                                   : filter.update_imu(gyro, accel, dt);
    (void)fs;
    QUADFTC_FUZZ_CHECK(quadftc::fuzz::unit(filter.attitude()));

    const quadftc::VehicleState<Scalar> x{filter.attitude(), gyro, pz, vz};
    const quadftc::LawOutput<Scalar> out = c.compute(x, sp);
    QUADFTC_FUZZ_CHECK(quadftc::fuzz::finite(out.wrench) && quadftc::fuzz::finite(out.z));
    QUADFTC_FUZZ_CHECK(quadftc::fuzz::finite(out.g2) && quadftc::fuzz::unit(out.error));
    const quadftc::Allocation<Scalar> a = alloc.allocate(c.effectiveness(), out.wrench);
    QUADFTC_FUZZ_CHECK((a.omega_sq.array() >= alloc.params().omega_sq_min).all());
    QUADFTC_FUZZ_CHECK((a.omega_sq.array() <= alloc.params().omega_sq_max).all());
    (void)c.adapt(out, a, dt);
    const quadftc::RotorCommands<Scalar, 4> cmd = rotors.template command<4>(a.omega_sq);
    for (int s = 0; s < 4; ++s) {
      QUADFTC_FUZZ_CHECK(cmd.speed(s) >= rotors.speed_min() && cmd.speed(s) <= rotors.speed_max());
      QUADFTC_FUZZ_CHECK(cmd.pulse_width_us(s) >= p_lo && cmd.pulse_width_us(s) <= p_hi);
      const std::uint32_t t = cmd.compare_ticks[static_cast<std::size_t>(s)];
      QUADFTC_FUZZ_CHECK(t >= t_lo && t <= t_hi);
    }
    if (adaptive) {
      const quadftc::ControllerEstimates<Scalar> e = quadftc::estimates_of<Scalar>(c);
      const auto& tr = e.theta_rho_hat;
      const auto& tk = e.theta_kappa_hat;
      QUADFTC_FUZZ_CHECK((tr.array() >= Scalar(0)).all() && (tr.array() <= Scalar(0.9)).all());
      QUADFTC_FUZZ_CHECK((tk.array() >= Scalar(0)).all() && (tk.array() <= Scalar(0.9)).all());
    }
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
    case 0: {
      quadftc::AdaptiveFtc<Scalar> c(v, g,
                                     paper ? quadftc::presets::paper_adaptation<Scalar>()
                                           : quadftc::presets::tuned_adaptation<Scalar>(),
                                     mixer, o);
      fly<Scalar>(in, c, true);
      break;
    }
    case 1: {
      quadftc::NominalBackstepping<Scalar> c(v, g, mixer, o);
      fly<Scalar>(in, c, false);
      break;
    }
    default: {
      quadftc::PidAttitude<Scalar> c(v, quadftc::presets::tuned_pid<Scalar>(), mixer, o);
      fly<Scalar>(in, c, false);
      break;
    }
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
