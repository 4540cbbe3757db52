// Tests of the RflySim X450 preset (presets.hpp) and its X mixer against arithmetic done
// here from the source's numbers (docs/rotor_loss.md "Vehicle"): hover PWM 1264.6 us, max
// thrust 34.2 N per rotor, thrust-to-weight 6.7, and PX4 quad-X motor order.

#include <cmath>

#include "quadftc/mixer.hpp"
#include "quadftc/presets.hpp"
#include "quadftc/rotor_output.hpp"
#include "test_support.hpp"

namespace {

using quadftc::test::per_type;

template <typename Scalar>
class PresetX450Test : public ::testing::Test {};
TYPED_TEST_SUITE(PresetX450Test, quadftc::test::Scalars, quadftc::test::ScalarNames);

// Tolerance per scalar, as a double (the comparisons below are in double).
template <typename S>
double tol(double f, double d) {
  return static_cast<double>(per_type<S>(f, d));
}

// omega [rad/s] from a PWM pulse with the source's map, written independently of the preset.
double source_speed_rad_s(double pwm_us) {
  const double sigma = (pwm_us - 1000.0) / 1000.0;
  return sigma < 0.05 ? 0.0 : 1197.53 * sigma + 238.2;
}

TYPED_TEST(PresetX450Test, HoverPwmFromThePreset) {
  using S = TypeParam;
  const auto v = quadftc::presets::rflysim_x450<S>();
  const quadftc::RotorOutput<S> out(quadftc::presets::rflysim_x450_pwm<S>(), v);
  ASSERT_EQ(out.status(), quadftc::Status::ok);
  // Hover: 4 rho omega^2 = m g.
  const S hover_speed = std::sqrt(v.mass_kg * v.gravity_mps2 / (S(4) * v.thrust_coeff));
  const S pwm = out.pulse_width_us(hover_speed);
  EXPECT_NEAR(static_cast<double>(pwm), 1264.6, 0.05);
  // The same speed back through the source's forward map.
  EXPECT_NEAR(source_speed_rad_s(static_cast<double>(pwm)), static_cast<double>(hover_speed),
              tol<S>(2e-3, 1e-8));
}

TYPED_TEST(PresetX450Test, PwmMapInvertsTheSourceMapOnItsRunningRange) {
  using S = TypeParam;
  const auto v = quadftc::presets::rflysim_x450<S>();
  const quadftc::RotorOutput<S> out(quadftc::presets::rflysim_x450_pwm<S>(), v);
  for (int step = 0; step <= 19; ++step) {
    const double pwm = 1050.0 + 50.0 * step;
    const double omega = source_speed_rad_s(pwm + 1e-9);
    EXPECT_NEAR(static_cast<double>(out.pulse_width_us(static_cast<S>(omega))), pwm, tol<S>(1e-3, 1e-8));
    EXPECT_NEAR(static_cast<double>(out.speed_from_pulse_width(static_cast<S>(pwm))), omega,
                tol<S>(2e-3, 1e-8));
  }
  // Speed limits: lowest running speed (sigma = 0.05) and full throttle (sigma = 1).
  EXPECT_NEAR(static_cast<double>(v.rotor_speed_min), 1197.53 * 0.05 + 238.2, 1e-3);
  EXPECT_NEAR(static_cast<double>(v.rotor_speed_max), 1435.73, 1e-3);
  EXPECT_EQ(source_speed_rad_s(1049.0), 0.0);
  EXPECT_EQ(static_cast<double>(quadftc::presets::rflysim_x450_pwm_stop_us<S>()), 1050.0);
}

TYPED_TEST(PresetX450Test, MaxThrustAndThrustToWeight) {
  using S = TypeParam;
  const auto v = quadftc::presets::rflysim_x450<S>();
  const S t_max = v.thrust_coeff * v.rotor_speed_max * v.rotor_speed_max;
  // 1.6575e-5 * 1435.73^2 = 34.166 N.
  EXPECT_NEAR(static_cast<double>(t_max), 34.2, 0.05);
  const S tw = S(4) * t_max / (v.mass_kg * v.gravity_mps2);
  EXPECT_NEAR(static_cast<double>(tw), 6.7, 0.05);
  // The X mixer's thrust row gives the same total.
  const quadftc::Mat4<S> m = quadftc::x_mixer(v);
  const quadftc::Vec4<S> full = quadftc::Vec4<S>::Constant(v.rotor_speed_max * v.rotor_speed_max);
  EXPECT_NEAR(static_cast<double>((m * full)(0)), 4.0 * 1.6575e-5 * 1435.73 * 1435.73, tol<S>(1e-3, 1e-9));
}

TYPED_TEST(PresetX450Test, XMixerFollowsPx4QuadXOrderAndSpin) {
  using S = TypeParam;
  const auto v = quadftc::presets::rflysim_x450<S>();
  const quadftc::Mat4<S> m = quadftc::x_mixer(v);
  const double a = 0.225 / std::sqrt(2.0);
  // PX4 quad_x: 1 front-right CCW, 2 rear-left CCW, 3 front-left CW, 4 rear-right CW.
  // FRD positions (x forward, y right); torque of thrust T along -z at (x, y): (-y T, x T).
  // CCW seen from above: drag yaws the body clockwise seen from above = +z (down) in FRD.
  const double x[4] = {a, -a, a, -a}, y[4] = {a, -a, -a, a}, yaw[4] = {1, 1, -1, -1};
  const double coeff_tol = tol<S>(1e-9, 1e-15);
  for (int s = 0; s < 4; ++s) {
    EXPECT_NEAR(static_cast<double>(m(0, s)), 1.6575e-5, coeff_tol);
    EXPECT_NEAR(static_cast<double>(m(1, s)), -y[s] * 1.6575e-5, coeff_tol) << "roll, motor " << s + 1;
    EXPECT_NEAR(static_cast<double>(m(2, s)), x[s] * 1.6575e-5, coeff_tol) << "pitch, motor " << s + 1;
    EXPECT_NEAR(static_cast<double>(m(3, s)), yaw[s] * 1.4232e-7, tol<S>(1e-12, 1e-18)) << "yaw, motor " << s + 1;
  }
}

TYPED_TEST(PresetX450Test, MotorAndRotorConstants) {
  using S = TypeParam;
  EXPECT_NEAR(static_cast<double>(quadftc::presets::rflysim_x450_motor_time_constant_s<S>()), 0.02, 1e-9);
  EXPECT_NEAR(static_cast<double>(quadftc::presets::rflysim_x450_rotor_inertia_kgm2<S>()), 1.287e-4, 1.287e-4 * tol<S>(1e-6, 1e-14));
}

}  // namespace
