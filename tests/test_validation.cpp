// Tests of the validation policy (params.hpp, docs/design.md §10) and of the Controller
// concept traits (controller.hpp): every field of every parameter aggregate, made invalid
// alone, is named by validate() (and by nothing else), the object built from it reports
// bad_params, and an AttitudeLoop built from it commands every rotor to its minimum speed
// and raises bad_params on every step.

#include <array>
#include <cmath>
#include <cstdint>
#include <functional>
#include <limits>
#include <string>
#include <vector>

#include "quadftc/adaptive_ftc.hpp"
#include "quadftc/attitude_loop.hpp"
#include "quadftc/backstepping.hpp"
#include "quadftc/controller.hpp"
#include "quadftc/madgwick.hpp"
#include "quadftc/mixer.hpp"
#include "quadftc/params.hpp"
#include "quadftc/pid.hpp"
#include "quadftc/presets.hpp"
#include "quadftc/rotor_output.hpp"
#include "test_support.hpp"

namespace {

namespace q = quadftc;
using q::Status;

// Every preset validates, at compile time.
static_assert(q::is_valid(q::presets::paper_testbed<float>().validate()), "paper testbed valid");
static_assert(q::is_valid(q::presets::paper_testbed<double>().validate()), "paper testbed valid");
static_assert(q::is_valid(q::presets::paper_gains<float>().validate()), "paper gains valid");
static_assert(q::is_valid(q::presets::tuned_gains<double>().validate()), "tuned gains valid");
static_assert(q::is_valid(q::presets::paper_adaptation<float>().validate()), "paper adaptation valid");
static_assert(q::is_valid(q::presets::tuned_adaptation<double>().validate()), "tuned adaptation valid");
static_assert(q::is_valid(q::presets::tuned_pid<float>().validate()), "tuned pid valid");
static_assert(q::is_valid(q::presets::paper_pwm<double>().validate(0.0, 14000.0)), "paper pwm valid");
static_assert(q::is_valid(q::BacksteppingOptions<float>{}.validate()), "default options valid");
static_assert(q::is_valid(q::AdaptiveOptions<double>{}.validate()), "default adaptive options valid");
static_assert(q::is_valid(q::MadgwickParams<float>{}.validate()), "default filter settings valid");
static_assert(q::presets::paper_testbed<float>().validate() == q::VehicleField::none, "none is the empty set");

// The Controller concept: the three laws model it; estimates only on the adaptive law.
static_assert(q::is_controller_v<q::NominalBackstepping<float>, float>, "nominal is a controller");
static_assert(q::is_controller_v<q::AdaptiveFtc<double>, double>, "adaptive is a controller");
static_assert(q::is_controller_v<q::PidAttitude<float>, float>, "pid is a controller");
static_assert(q::has_estimates_v<q::AdaptiveFtc<float>, float>, "adaptive has estimates");
static_assert(!q::has_estimates_v<q::PidAttitude<float>, float>, "pid has no estimates");
static_assert(!q::has_estimates_v<q::NominalBackstepping<double>, double>, "nominal has no estimates");
// A bare law is not a controller: no effectiveness(), no adapt().
static_assert(q::has_compute_v<q::BacksteppingLaw<float>, float>, "the law computes");
static_assert(!q::has_effectiveness_v<q::BacksteppingLaw<float>, float>, "the law has no effectiveness");
static_assert(!q::has_adapt_v<q::BacksteppingLaw<float>, float>, "the law does not adapt");
static_assert(!q::is_controller_v<q::BacksteppingLaw<float>, float>, "the law is not a controller");
// Each required member is detected on its own: a type missing one fails only that trait.
struct NoReset {
  q::LawOutput<float> compute(const q::VehicleState<float>&, const q::Setpoint<float>&);
  q::Mat4<float> effectiveness() const;
  q::Status adapt(const q::LawOutput<float>&, const q::Allocation<float>&, float);
  q::Status status() const;
};
static_assert(q::has_compute_v<NoReset, float> && q::has_effectiveness_v<NoReset, float> &&
                  q::has_adapt_v<NoReset, float> && q::has_status_v<NoReset> && !q::has_reset_v<NoReset>,
              "only reset() is missing");
static_assert(!q::is_controller_v<NoReset, float>, "missing reset(): not a controller");
struct WrongCompute {
  q::Vec4<float> compute(const q::VehicleState<float>&, const q::Setpoint<float>&);  // not a LawOutput
};
static_assert(!q::has_compute_v<WrongCompute, float>, "compute() must return LawOutput");

template <typename S>
class ValidationTest : public ::testing::Test {
 protected:
  // A vehicle whose rotors idle at 1000 rpm, so "minimum" is distinguishable from 0.
  static q::VehicleParams<S> vehicle() {
    q::VehicleParams<S> v = q::presets::paper_testbed<S>();
    v.rotor_speed_min = S(1000);
    return v;
  }
  static q::Mat4<S> mixer() { return q::plus_mixer(q::presets::paper_testbed<S>()); }
  static q::RotorOutput<S> output() { return q::RotorOutput<S>(q::presets::paper_pwm<S>(), vehicle()); }

  // Ticks of the 1000 rpm minimum by eq. (35) and the 108 MHz timer, computed here.
  static std::uint32_t min_ticks() { return static_cast<std::uint32_t>(std::lround((9.857e-4 * 1000.0 + 4.584) * 108.0)); }

  static q::ImuSample<S> tilted_imu() {
    q::ImuSample<S> imu;
    imu.gyro_rad_s = q::Vec3<S>(S(0.5), S(-0.2), S(0.1));
    imu.accel_mps2 = q::Vec3<S>(S(0), S(-3), S(-9));
    imu.mag.setZero();
    return imu;
  }

  // The loop refuses: status bad_params, and every step (full and state-fed) commands every
  // rotor to `speed` with `ticks`, zero wrench, bad_params.
  template <typename C>
  static void expect_loop_refuses(const C& controller, const q::RotorOutput<S>& out,
                                  const q::MadgwickParams<S>& filter, S speed, std::uint32_t ticks,
                                  const std::string& what) {
    SCOPED_TRACE(what);
    q::AttitudeLoop<S, C> loop(controller, q::allocator_params(vehicle()), out, filter);
    EXPECT_TRUE(q::has(loop.status(), Status::bad_params));
    const q::Setpoint<S> sp{q::from_euler_zyx<S>(S(0.2), S(0), S(0)), S(0)};
    for (int k = 0; k < 3; ++k) {
      const q::StepResult<S> r = loop.step(tilted_imu(), sp, S(1e-3));
      EXPECT_TRUE(q::has(r.status, Status::bad_params));
      EXPECT_EQ(r.wrench, q::Vec4<S>::Zero());
      EXPECT_EQ(r.saturated, 0u);
      for (int s = 0; s < 4; ++s) {
        EXPECT_EQ(r.speed(s), speed);
        EXPECT_EQ(r.omega_sq(s), speed * speed);
        EXPECT_EQ(r.compare_ticks[static_cast<std::size_t>(s)], ticks);
      }
      const q::VehicleState<S> x{q::from_euler_zyx<S>(S(0.5), S(0.1), S(0)), q::Vec3<S>(S(1), S(0), S(0)), S(0), S(0)};
      const q::StepResult<S> rs = loop.step_state(x, sp, S(1e-3));
      EXPECT_TRUE(q::has(rs.status, Status::bad_params));
      EXPECT_EQ(rs.speed, q::Vec4<S>::Constant(speed));
      EXPECT_TRUE(q::all_finite(rs.attitude.coeffs()));
    }
  }
  template <typename C>
  static void expect_loop_refuses(const C& controller, const std::string& what) {
    expect_loop_refuses(controller, output(), q::MadgwickParams<S>{}, S(1000), min_ticks(), what);
  }

  static q::NominalBackstepping<S> nominal(const q::VehicleParams<S>& v, const q::BacksteppingGains<S>& g,
                                           const q::BacksteppingOptions<S>& o = {}) {
    return q::NominalBackstepping<S>(v, g, mixer(), o);
  }
  static q::AdaptiveFtc<S> adaptive(const q::VehicleParams<S>& v, const q::BacksteppingGains<S>& g,
                                    const q::AdaptationGains<S>& a, const q::BacksteppingOptions<S>& o = {},
                                    const q::AdaptiveOptions<S>& ao = {}) {
    return q::AdaptiveFtc<S>(v, g, a, mixer(), o, ao);
  }
  static q::PidAttitude<S> pid(const q::VehicleParams<S>& v, const q::PidGains<S>& g,
                               const q::BacksteppingOptions<S>& o = {}) {
    return q::PidAttitude<S>(v, g, mixer(), o);
  }
};
TYPED_TEST_SUITE(ValidationTest, quadftc::test::Scalars, quadftc::test::ScalarNames);

template <typename S>
S nan_v() {
  return std::numeric_limits<S>::quiet_NaN();
}
template <typename S>
S inf_v() {
  return std::numeric_limits<S>::infinity();
}

// The valid configuration flies: the same loop, valid, does not command the minimum. This
// is what makes the refusal tests below able to fail.
TYPED_TEST(ValidationTest, ValidLoopDoesNotCommandTheMinimum) {
  using S = TypeParam;
  const auto c = this->adaptive(this->vehicle(), q::presets::tuned_gains<S>(), q::presets::tuned_adaptation<S>());
  q::AttitudeLoop<S, q::AdaptiveFtc<S>> loop(c, q::allocator_params(this->vehicle()), this->output());
  EXPECT_EQ(loop.status(), Status::ok);
  const q::StepResult<S> r = loop.step(this->tilted_imu(), q::Setpoint<S>{q::Quat<S>::Identity(), S(0)}, S(1e-3));
  EXPECT_FALSE(q::has(r.status, Status::bad_params));
  EXPECT_GT(r.speed.maxCoeff(), S(5000));
  EXPECT_GT(r.wrench(0), S(0));
}

TYPED_TEST(ValidationTest, EveryVehicleFieldIsNamedAndRefused) {
  using S = TypeParam;
  using F = q::VehicleField;
  struct Case {
    F field;
    std::function<void(q::VehicleParams<S>&)> spoil;
  };
  const std::vector<Case> cases = {
      {F::mass_kg, [](auto& v) { v.mass_kg = S(0); }},
      {F::mass_kg, [](auto& v) { v.mass_kg = nan_v<S>(); }},
      {F::mass_kg, [](auto& v) { v.mass_kg = S(2e3); }},
      {F::inertia_kgm2, [](auto& v) { v.inertia_kgm2[0] = S(-1e-3); }},
      {F::inertia_kgm2, [](auto& v) { v.inertia_kgm2[2] = inf_v<S>(); }},
      {F::inertia_kgm2, [](auto& v) { v.inertia_kgm2[1] = std::numeric_limits<S>::denorm_min(); }},
      {F::arm_length_m, [](auto& v) { v.arm_length_m = S(-0.115); }},
      {F::arm_length_m, [](auto& v) { v.arm_length_m = nan_v<S>(); }},
      {F::thrust_coeff, [](auto& v) { v.thrust_coeff = S(0); }},
      {F::torque_coeff, [](auto& v) { v.torque_coeff = inf_v<S>(); }},
      {F::gravity_mps2, [](auto& v) { v.gravity_mps2 = S(0); }},
      {F::gravity_mps2, [](auto& v) { v.gravity_mps2 = S(-9.81); }},
      {F::rotor_speed_min, [](auto& v) { v.rotor_speed_min = S(-1); }},
      {F::rotor_speed_min, [](auto& v) { v.rotor_speed_min = nan_v<S>(); }},
      {F::rotor_speed_max, [](auto& v) { v.rotor_speed_max = S(500); }},  // below the 1000 rpm minimum
      {F::rotor_speed_max, [](auto& v) { v.rotor_speed_max = inf_v<S>(); }},
  };
  for (const Case& k : cases) {
    q::VehicleParams<S> v = this->vehicle();
    k.spoil(v);
    const std::string name = q::field_name(k.field);
    EXPECT_EQ(v.validate(), k.field) << name;
    // Every law refuses the vehicle, and the loop built from it commands the minimum.
    const auto nominal = this->nominal(v, q::presets::tuned_gains<S>());
    const auto adaptive = this->adaptive(v, q::presets::tuned_gains<S>(), q::presets::tuned_adaptation<S>());
    const auto pid = this->pid(v, q::presets::tuned_pid<S>());
    EXPECT_EQ(nominal.status(), Status::bad_params) << name;
    EXPECT_EQ(adaptive.status(), Status::bad_params) << name;
    EXPECT_EQ(pid.status(), Status::bad_params) << name;
    this->expect_loop_refuses(nominal, "nominal, vehicle " + name);
    this->expect_loop_refuses(adaptive, "adaptive, vehicle " + name);
    this->expect_loop_refuses(pid, "pid, vehicle " + name);
  }
  EXPECT_STREQ(q::field_name(F::gravity_mps2), "gravity_mps2");
  EXPECT_STREQ(q::field_name(F::none), "none");
  EXPECT_STREQ(q::field_name(F::rotor_speed_max | F::arm_length_m), "arm_length_m");  // lowest first
}

TYPED_TEST(ValidationTest, EveryBacksteppingGainIsNamedAndRefused) {
  using S = TypeParam;
  using F = q::BacksteppingGainsField;
  struct Case {
    F field;
    std::function<void(q::BacksteppingGains<S>&)> spoil;
  };
  const std::vector<Case> cases = {
      {F::c1, [](auto& g) { g.c1 = S(0); }},   {F::c1, [](auto& g) { g.c1 = nan_v<S>(); }},
      {F::c2, [](auto& g) { g.c2 = S(-16); }}, {F::d, [](auto& g) { g.d[0] = S(0); }},
      {F::d, [](auto& g) { g.d[3] = inf_v<S>(); }}, {F::k, [](auto& g) { g.k[1] = S(-1); }},
      {F::k, [](auto& g) { g.k[2] = nan_v<S>(); }},
  };
  for (const Case& k : cases) {
    q::BacksteppingGains<S> g = q::presets::tuned_gains<S>();
    k.spoil(g);
    const std::string name = q::field_name(k.field);
    EXPECT_EQ(g.validate(), k.field) << name;
    EXPECT_EQ(q::BacksteppingLaw<S>(this->vehicle(), g).status(), Status::bad_params) << name;
    const auto nominal = this->nominal(this->vehicle(), g);
    const auto adaptive = this->adaptive(this->vehicle(), g, q::presets::tuned_adaptation<S>());
    EXPECT_EQ(nominal.status(), Status::bad_params) << name;
    EXPECT_EQ(adaptive.status(), Status::bad_params) << name;
    this->expect_loop_refuses(nominal, "nominal, gain " + name);
    this->expect_loop_refuses(adaptive, "adaptive, gain " + name);
  }
}

TYPED_TEST(ValidationTest, EveryBacksteppingOptionIsNamedAndRefused) {
  using S = TypeParam;
  using F = q::BacksteppingOptionsField;
  struct Case {
    F field;
    std::function<void(q::BacksteppingOptions<S>&)> spoil;
  };
  const std::vector<Case> cases = {
      {F::mode, [](auto& o) { o.mode = static_cast<q::ControlMode>(9); }},
      {F::switching, [](auto& o) { o.switching = static_cast<q::HemisphereSwitching>(9); }},
      {F::hysteresis_margin, [](auto& o) { o.hysteresis_margin = S(0); }},
      {F::hysteresis_margin, [](auto& o) { o.hysteresis_margin = S(1); }},
      {F::min_r33, [](auto& o) { o.min_r33 = S(0); }},
      {F::min_r33, [](auto& o) { o.min_r33 = S(1.5); }},
      {F::min_r33, [](auto& o) { o.min_r33 = nan_v<S>(); }},
  };
  for (const Case& k : cases) {
    q::BacksteppingOptions<S> o{};
    k.spoil(o);
    const std::string name = q::field_name(k.field);
    EXPECT_EQ(o.validate(), k.field) << name;
    const auto nominal = this->nominal(this->vehicle(), q::presets::tuned_gains<S>(), o);
    const auto adaptive = this->adaptive(this->vehicle(), q::presets::tuned_gains<S>(), q::presets::tuned_adaptation<S>(), o);
    const auto pid = this->pid(this->vehicle(), q::presets::tuned_pid<S>(), o);
    EXPECT_EQ(nominal.status(), Status::bad_params) << name;
    EXPECT_EQ(adaptive.status(), Status::bad_params) << name;
    EXPECT_EQ(pid.status(), Status::bad_params) << name;
    this->expect_loop_refuses(nominal, "nominal, option " + name);
    this->expect_loop_refuses(adaptive, "adaptive, option " + name);
    this->expect_loop_refuses(pid, "pid, option " + name);
  }
}

TYPED_TEST(ValidationTest, EveryAdaptationGainIsNamedAndRefused) {
  using S = TypeParam;
  using F = q::AdaptationGainsField;
  struct Case {
    F field;
    std::function<void(q::AdaptationGains<S>&)> spoil;
  };
  const std::vector<Case> cases = {
      {F::sigma_rho, [](auto& a) { a.sigma_rho[0] = S(-1e-3); }},
      {F::sigma_rho, [](auto& a) { a.sigma_rho[3] = nan_v<S>(); }},
      {F::sigma_kappa, [](auto& a) { a.sigma_kappa[1] = inf_v<S>(); }},
      {F::theta_min, [](auto& a) { a.theta_min = S(-0.1); }},
      {F::theta_min, [](auto& a) { a.theta_min = nan_v<S>(); }},
      {F::theta_max, [](auto& a) { a.theta_max = S(1); }},  // a column of B_hat could vanish
      {F::theta_max, [](auto& a) { a.theta_max = S(-0.5); }},
      {F::theta_min | F::theta_max, [](auto& a) { a.theta_min = S(0.95); }},  // above theta_max
  };
  for (const Case& k : cases) {
    q::AdaptationGains<S> a = q::presets::tuned_adaptation<S>();
    k.spoil(a);
    const std::string name = q::field_name(k.field);
    EXPECT_EQ(a.validate(), k.field) << name;
    const auto adaptive = this->adaptive(this->vehicle(), q::presets::tuned_gains<S>(), a);
    EXPECT_EQ(adaptive.status(), Status::bad_params) << name;
    EXPECT_EQ(adaptive.theta_rho_hat(), q::Vec4<S>::Zero()) << name;
    EXPECT_EQ(adaptive.effectiveness(), this->mixer()) << name;  // B_hat = M: nothing estimated
    this->expect_loop_refuses(adaptive, "adaptive, adaptation " + name);
  }
  // sigma = 0 (that estimate disabled) and theta_min = theta_max are valid.
  q::AdaptationGains<S> a = q::presets::tuned_adaptation<S>();
  a.sigma_kappa = {S(0), S(0), S(0), S(0)};
  a.theta_min = a.theta_max;
  EXPECT_TRUE(q::is_valid(a.validate()));
}

TYPED_TEST(ValidationTest, EveryAdaptiveOptionIsNamedAndRefused) {
  using S = TypeParam;
  using F = q::AdaptiveOptionsField;
  struct Case {
    F field;
    std::function<void(q::AdaptiveOptions<S>&)> spoil;
  };
  const std::vector<Case> cases = {
      {F::saturation, [](auto& o) { o.saturation = static_cast<q::SaturationPolicy>(5); }},
      {F::max_dt_s, [](auto& o) { o.max_dt_s = S(0); }},
      {F::max_dt_s, [](auto& o) { o.max_dt_s = inf_v<S>(); }},
  };
  for (const Case& k : cases) {
    q::AdaptiveOptions<S> o{};
    k.spoil(o);
    const std::string name = q::field_name(k.field);
    EXPECT_EQ(o.validate(), k.field) << name;
    const auto adaptive =
        this->adaptive(this->vehicle(), q::presets::tuned_gains<S>(), q::presets::tuned_adaptation<S>(), {}, o);
    EXPECT_EQ(adaptive.status(), Status::bad_params) << name;
    this->expect_loop_refuses(adaptive, "adaptive, adaptive option " + name);
  }
}

TYPED_TEST(ValidationTest, EveryPidGainIsNamedAndRefused) {
  using S = TypeParam;
  using F = q::PidGainsField;
  struct Case {
    F field;
    std::function<void(q::PidGains<S>&)> spoil;
  };
  const std::vector<Case> cases = {
      {F::kp, [](auto& g) { g.kp[0] = S(0); }},
      {F::ki, [](auto& g) { g.ki[1] = S(-1); }},
      {F::kd, [](auto& g) { g.kd[2] = nan_v<S>(); }},
      {F::integral_limit, [](auto& g) { g.integral_limit[0] = S(-3); }},
      {F::kp_z, [](auto& g) { g.kp_z = S(0); }},
      {F::kd_z, [](auto& g) { g.kd_z = inf_v<S>(); }},
  };
  for (const Case& k : cases) {
    q::PidGains<S> g = q::presets::tuned_pid<S>();
    k.spoil(g);
    const std::string name = q::field_name(k.field);
    EXPECT_EQ(g.validate(), k.field) << name;
    const auto pid = this->pid(this->vehicle(), g);
    EXPECT_EQ(pid.status(), Status::bad_params) << name;
    this->expect_loop_refuses(pid, "pid, gain " + name);
  }
  // ki = 0 and integral_limit = 0 (no integrator) are valid.
  q::PidGains<S> g = q::presets::tuned_pid<S>();
  g.ki = {S(0), S(0), S(0)};
  g.integral_limit = {S(0), S(0), S(0)};
  EXPECT_TRUE(q::is_valid(g.validate()));
}

TYPED_TEST(ValidationTest, EveryPwmFieldIsNamedAndTheLoopSendsNoPulse) {
  using S = TypeParam;
  using F = q::PwmField;
  struct Case {
    F field;
    std::function<void(q::PwmParams<S>&)> spoil;
  };
  const std::vector<Case> cases = {
      {F::slope_us_per_rpm, [](auto& p) { p.slope_us_per_rpm = S(0); }},
      {F::offset_us, [](auto& p) { p.offset_us = inf_v<S>(); }},
      {F::timer_clock_hz, [](auto& p) { p.timer_clock_hz = S(-1); }},
      {F::pulse_range, [](auto& p) { p.offset_us = S(-10); }},  // negative pulse at 1000 rpm
  };
  const auto adaptive =
      this->adaptive(this->vehicle(), q::presets::tuned_gains<S>(), q::presets::tuned_adaptation<S>());
  for (const Case& k : cases) {
    q::PwmParams<S> p = q::presets::paper_pwm<S>();
    k.spoil(p);
    const std::string name = q::field_name(k.field);
    EXPECT_EQ(p.validate(S(1000), S(14000)), k.field) << name;
    const q::RotorOutput<S> out(p, this->vehicle());
    EXPECT_EQ(out.status(), Status::bad_params) << name;
    // The output's own minimum is unusable: no pulse at all.
    this->expect_loop_refuses(adaptive, out, q::MadgwickParams<S>{}, S(0), 0u, "pwm " + name);
  }
  EXPECT_EQ(q::presets::paper_pwm<S>().validate(S(2000), S(1000)), F::speed_range);
}

TYPED_TEST(ValidationTest, EveryFilterSettingIsNamedAndRefused) {
  using S = TypeParam;
  using F = q::MadgwickField;
  struct Case {
    F field;
    std::function<void(q::MadgwickParams<S>&)> spoil;
  };
  const std::vector<Case> cases = {
      {F::beta, [](auto& p) { p.beta = S(-0.1); }},
      {F::beta, [](auto& p) { p.beta = nan_v<S>(); }},
      {F::frame, [](auto& p) { p.frame = static_cast<q::EarthFrame>(3); }},
      {F::max_dt_s, [](auto& p) { p.max_dt_s = S(0); }},
  };
  const auto nominal = this->nominal(this->vehicle(), q::presets::tuned_gains<S>());
  for (const Case& k : cases) {
    q::MadgwickParams<S> p{};
    k.spoil(p);
    const std::string name = q::field_name(k.field);
    EXPECT_EQ(p.validate(), k.field) << name;
    EXPECT_EQ(q::Madgwick<S>(p).status(), Status::bad_params) << name;
    this->expect_loop_refuses(nominal, this->output(), p, S(1000), this->min_ticks(), "filter " + name);
  }
}

// A non-finite mixer is refused by every controller (not a parameter aggregate, same policy).
TYPED_TEST(ValidationTest, NonFiniteMixerIsRefused) {
  using S = TypeParam;
  q::Mat4<S> m = this->mixer();
  m(1, 3) = nan_v<S>();
  const q::NominalBackstepping<S> nominal(this->vehicle(), q::presets::tuned_gains<S>(), m);
  const q::PidAttitude<S> pid(this->vehicle(), q::presets::tuned_pid<S>(), m);
  EXPECT_EQ(nominal.status(), Status::bad_params);
  EXPECT_EQ(pid.status(), Status::bad_params);
  EXPECT_TRUE(q::all_finite(nominal.effectiveness()) && q::all_finite(pid.effectiveness()));
  this->expect_loop_refuses(nominal, "nominal, mixer");
  this->expect_loop_refuses(pid, "pid, mixer");
}

// Estimates reach StepResult only from a controller that has them.
TYPED_TEST(ValidationTest, EstimatesComeFromTheTrait) {
  using S = TypeParam;
  const auto pid = this->pid(this->vehicle(), q::presets::tuned_pid<S>());
  const auto e = q::estimates_of<S>(pid);
  EXPECT_EQ(e.theta_rho_hat, q::Vec4<S>::Zero());
  EXPECT_EQ(e.theta_max, S(0));
  const auto adaptive = this->adaptive(this->vehicle(), q::presets::tuned_gains<S>(), q::presets::tuned_adaptation<S>());
  EXPECT_EQ(q::estimates_of<S>(adaptive).theta_max, q::presets::tuned_adaptation<S>().theta_max);
}

}  // namespace
