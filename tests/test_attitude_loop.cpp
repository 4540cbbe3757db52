// Tests of attitude_loop.hpp: step_state equals the stages composed by hand, the full
// step with Madgwick in the loop holds hover and recovers from the paper's Experiment 1
// fault on the simulated plant (sim/, motor lag and rotor limits), a 30 deg roll setpoint,
// status propagation from every stage, no heap in any step, and the state size target.

#include "quadftc/attitude_loop.hpp"

#include <array>
#include <cmath>
#include <cstdio>
#include <limits>

#include "quadftc/adaptive_ftc.hpp"
#include "quadftc/indi.hpp"
#include "quadftc/mixer.hpp"
#include "quadftc/pid.hpp"
#include "quadftc/presets.hpp"
#include "quadftc/sim/plant.hpp"
#include "test_support.hpp"

namespace {

using quadftc::AdaptiveFtc;
using quadftc::AttitudeLoop;
using quadftc::Constants;
using quadftc::ImuSample;
using quadftc::Mat4;
using quadftc::NominalBackstepping;
using quadftc::PidAttitude;
using quadftc::Quat;
using quadftc::Setpoint;
using quadftc::Status;
using quadftc::StepResult;
using quadftc::Vec3;
using quadftc::Vec4;
using quadftc::VehicleParams;
using quadftc::VehicleState;
using quadftc::test::per_type;

template <typename S>
struct Testbed {
  VehicleParams<S> vehicle = quadftc::presets::paper_testbed<S>();
  Mat4<S> M = quadftc::plus_mixer(vehicle);
  quadftc::RotorOutput<S> output{quadftc::presets::paper_pwm<S>(), vehicle};

  AdaptiveFtc<S> adaptive() const {
    return AdaptiveFtc<S>(vehicle, quadftc::presets::tuned_gains<S>(), quadftc::presets::tuned_adaptation<S>(), M);
  }
  NominalBackstepping<S> nominal() const { return NominalBackstepping<S>(vehicle, quadftc::presets::tuned_gains<S>(), M); }
  PidAttitude<S> pid() const { return PidAttitude<S>(vehicle, quadftc::presets::tuned_pid<S>(), M); }
  template <typename C>
  AttitudeLoop<S, C> loop(const C& c) const {
    return AttitudeLoop<S, C>(c, quadftc::allocator_params(vehicle), output);
  }
};

template <typename S>
S tilt_deg(const Quat<S>& q) {
  return quadftc::tilt_angle(q) * Constants<S>::rad_to_deg();
}

template <typename S>
class AttitudeLoopTest : public ::testing::Test {
 protected:
  Testbed<S> tb;

  // Closed loop on sim::Plant from hover; `full` runs the filter, otherwise step_state with
  // the true state. Returns the rms tilt [deg] over [3 s, end].
  //
  // The filter's accelerometer sample is that of a vehicle on a gimbal stand (attitude free,
  // centre held): R^T (0, 0, -g). In free flight without drag the specific force is
  // always along body z, so the accelerometer cannot see tilt and the filter's correction
  // pulls the estimate level while the real vehicle tilts (docs/theory.md, open points);
  // that belongs to the simulation study, not to this wiring test.
  template <typename C>
  S run_exp1(AttitudeLoop<S, C>& loop, bool full, S duration_s, S* peak_after_fault, StepResult<S>* last,
             Quat<S>* true_attitude) {
    quadftc::sim::FaultSchedule<S, 4> faults;
    faults.rotor[0] = quadftc::sim::step_fault<S>(S(1), S(0.8), S(0.8));
    quadftc::sim::Plant<S, 4> plant(quadftc::sim::plant_params(tb.vehicle, tb.M), faults);
    const S hover = std::sqrt(tb.vehicle.mass_kg * tb.vehicle.gravity_mps2 / (S(4) * tb.vehicle.thrust_coeff));
    plant.reset(quadftc::sim::RigidBodyState<S>{}, Vec4<S>::Constant(hover));
    const Setpoint<S> sp{Quat<S>::Identity(), S(0)};
    const S dt = S(1e-3);
    S sum = S(0);
    int count = 0;
    *peak_after_fault = S(0);
    const int steps = static_cast<int>(duration_s / dt + S(0.5));
    for (int n = 0; n < steps; ++n) {
      const S t = S(n) * dt;
      const auto& x = plant.state();
      StepResult<S> r;
      if (full) {
        const Vec3<S> accel =
            quadftc::rotation_matrix(x.attitude).transpose() * Vec3<S>(S(0), S(0), -tb.vehicle.gravity_mps2);
        const ImuSample<S> imu{x.body_rate_rad_s, accel, Vec3<S>::Zero(), false};
        r = loop.step(imu, sp, dt);
      } else {
        r = loop.step_state(VehicleState<S>{x.attitude, x.body_rate_rad_s, x.position_m.z(), x.velocity_mps.z()}, sp,
                            dt);
      }
      (void)plant.command(r.omega_sq);
      plant.step(dt);
      const S tilt = tilt_deg(plant.state().attitude);
      if (t >= S(1)) *peak_after_fault = std::max(*peak_after_fault, tilt);
      if (t >= S(3)) {
        sum += tilt * tilt;
        ++count;
      }
      *last = r;
    }
    *true_attitude = plant.state().attitude;
    return std::sqrt(sum / S(count));
  }
};
TYPED_TEST_SUITE(AttitudeLoopTest, quadftc::test::Scalars, quadftc::test::ScalarNames);

TYPED_TEST(AttitudeLoopTest, StepStateEqualsStagesComposedByHand) {
  using S = TypeParam;
  auto loop = this->tb.loop(this->tb.adaptive());
  AdaptiveFtc<S> ctrl = this->tb.adaptive();
  const quadftc::Allocator<S> alloc(quadftc::allocator_params(this->tb.vehicle));
  const Setpoint<S> sp{quadftc::from_euler_zyx<S>(S(0.1), S(0), S(0.2)), S(0)};
  for (int i = 0; i < 20; ++i) {
    const S a = S(i) * S(0.01);
    const VehicleState<S> x{quadftc::from_euler_zyx<S>(a, -a, S(0.5) * a), Vec3<S>(S(0.3) - a, a, S(0.1)), S(0),
                            S(0)};
    const StepResult<S> r = loop.step_state(x, sp, S(1e-3));
    const quadftc::LawOutput<S> law = ctrl.compute(x, sp);
    // AdaptiveFtc allocates B_hat itself, by the rank-one form of eq. (15).
    const quadftc::Allocation<S> al = ctrl.allocate(alloc, law.wrench);
    const Status st = ctrl.adapt(law, al, S(1e-3));
    const auto cmd = this->tb.output.template command<4>(al.omega_sq);
    EXPECT_EQ(r.omega_sq, al.omega_sq);
    EXPECT_EQ(r.wrench, law.wrench);
    EXPECT_EQ(r.speed, cmd.speed);
    EXPECT_EQ(r.pulse_width_us, cmd.pulse_width_us);
    EXPECT_EQ(r.compare_ticks, cmd.compare_ticks);
    EXPECT_EQ(r.theta_rho_hat, ctrl.theta_rho_hat());
    EXPECT_EQ(r.theta_kappa_hat, ctrl.theta_kappa_hat());
    EXPECT_EQ(r.saturated, al.saturated);
    EXPECT_EQ(r.status, law.status | al.status | st | cmd.status);
  }
  // The pulse widths follow eq. (35) from the applied squared speeds (hand formula).
  const StepResult<S> r = loop.step_state(VehicleState<S>{Quat<S>::Identity(), Vec3<S>::Zero(), S(0), S(0)}, sp,
                                          S(1e-3));
  for (int s = 0; s < 4; ++s) {
    const S rpm = std::sqrt(r.omega_sq(s));
    EXPECT_NEAR(r.pulse_width_us(s), S(9.857e-4) * rpm + S(4.584), per_type<S>(1e-5, 1e-10));
  }
}

// The paper's Experiment 1 (alpha_1 = beta_1 = 0.8 at t = 1 s) at hover, attitude mode:
// the adaptive loop recovers and beats the nominal law in rms tilt; estimates move towards
// theta_rho_1 = 0.2 and stay in Theta.
TYPED_TEST(AttitudeLoopTest, Exp1FaultRecoveryAdaptiveBeatsNominal) {
  using S = TypeParam;
  S peak_a, peak_n;
  StepResult<S> last_a, last_n;
  Quat<S> qa, qn;
  auto adaptive = this->tb.loop(this->tb.adaptive());
  auto nominal = this->tb.loop(this->tb.nominal());
  const S rms_a = this->run_exp1(adaptive, false, S(6), &peak_a, &last_a, &qa);
  const S rms_n = this->run_exp1(nominal, false, S(6), &peak_n, &last_n, &qn);
  std::printf("exp1 (true state): adaptive peak %.2f deg rms %.3f deg theta_rho_1 %.3f; nominal peak %.2f rms %.3f\n",
              static_cast<double>(peak_a), static_cast<double>(rms_a), static_cast<double>(last_a.theta_rho_hat(0)),
              static_cast<double>(peak_n), static_cast<double>(rms_n));
  EXPECT_LT(rms_a, S(0.5) * rms_n);
  EXPECT_LT(peak_a, S(5));
  EXPECT_GT(last_a.theta_rho_hat(0), S(0.1));
  EXPECT_LE(last_a.theta_rho_hat.maxCoeff(), S(0.9));
  EXPECT_GE(last_a.theta_rho_hat.minCoeff(), S(0));
  EXPECT_LT(tilt_deg(qa), S(1));
  EXPECT_EQ(last_n.theta_rho_hat, Vec4<S>::Zero());
}

// Same fault with Madgwick in the loop (gyro = body rate, gimbal-stand accelerometer): the
// vehicle recovers and the estimate tracks the truth.
TYPED_TEST(AttitudeLoopTest, FullStepWithFilterSurvivesExp1) {
  using S = TypeParam;
  S peak;
  StepResult<S> last;
  Quat<S> q_true;
  auto loop = this->tb.loop(this->tb.adaptive());
  const S rms = this->run_exp1(loop, true, S(6), &peak, &last, &q_true);
  std::printf("exp1 (Madgwick in loop): peak %.2f deg, rms %.3f deg, theta_rho_1 %.3f\n", static_cast<double>(peak),
              static_cast<double>(rms), static_cast<double>(last.theta_rho_hat(0)));
  EXPECT_LT(peak, S(5));
  EXPECT_LT(rms, S(0.5));
  const Quat<S> d = q_true.conjugate() * loop.filter().attitude();
  EXPECT_LT(S(2) * std::atan2(d.vec().norm(), std::abs(d.w())) * Constants<S>::rad_to_deg(), S(2));
}

TYPED_TEST(AttitudeLoopTest, ThirtyDegreeRollSetpointOnThePlant) {
  using S = TypeParam;
  auto loop = this->tb.loop(this->tb.adaptive());
  quadftc::sim::Plant<S, 4> plant(quadftc::sim::plant_params(this->tb.vehicle, this->tb.M),
                                  quadftc::sim::FaultSchedule<S, 4>{});
  const S hover = std::sqrt(this->tb.vehicle.mass_kg * this->tb.vehicle.gravity_mps2 / (S(4) * this->tb.vehicle.thrust_coeff));
  plant.reset(quadftc::sim::RigidBodyState<S>{}, Vec4<S>::Constant(hover));
  const Setpoint<S> sp{quadftc::from_euler_zyx<S>(S(30) * Constants<S>::deg_to_rad(), S(0), S(0)), S(0)};
  for (int n = 0; n < 3000; ++n) {
    const auto& x = plant.state();
    const StepResult<S> r =
        loop.step_state(VehicleState<S>{x.attitude, x.body_rate_rad_s, S(0), S(0)}, sp, S(1e-3));
    (void)plant.command(r.omega_sq);
    plant.step(S(1e-3));
  }
  const Vec3<S> e = quadftc::to_euler_zyx(plant.state().attitude) * Constants<S>::rad_to_deg();
  EXPECT_NEAR(e.x(), S(30), S(0.2));
  EXPECT_NEAR(e.y(), S(0), S(0.2));
  EXPECT_NEAR(e.z(), S(0), S(0.2));
  // No fault: estimates stay near 0.
  EXPECT_LT(loop.controller().theta_rho_hat().maxCoeff(), S(0.1));
}

// No fault, 20 deg roll start (the no-fault-tilt20 scenario with the true state): the
// transient alone must not teach the estimates a fault.
TYPED_TEST(AttitudeLoopTest, HealthyTiltRecoveryDoesNotDriftEstimates) {
  using S = TypeParam;
  auto loop = this->tb.loop(this->tb.adaptive());
  quadftc::sim::Plant<S, 4> plant(quadftc::sim::plant_params(this->tb.vehicle, this->tb.M),
                                  quadftc::sim::FaultSchedule<S, 4>{});
  const S hover = std::sqrt(this->tb.vehicle.mass_kg * this->tb.vehicle.gravity_mps2 / (S(4) * this->tb.vehicle.thrust_coeff));
  quadftc::sim::RigidBodyState<S> x0;
  x0.attitude = quadftc::from_euler_zyx<S>(S(20) * Constants<S>::deg_to_rad(), S(0), S(0));
  plant.reset(x0, Vec4<S>::Constant(hover));
  S worst = S(0);
  int saturated = 0;
  for (int n = 0; n < 4000; ++n) {
    const auto& x = plant.state();
    const StepResult<S> r = loop.step_state(VehicleState<S>{x.attitude, x.body_rate_rad_s, S(0), S(0)},
                                            Setpoint<S>{Quat<S>::Identity(), S(0)}, S(1e-3));
    worst = std::max({worst, r.theta_rho_hat.maxCoeff(), r.theta_kappa_hat.maxCoeff()});
    if (r.saturated != 0u) ++saturated;
    (void)plant.command(r.omega_sq);
    plant.step(S(1e-3));
  }
  std::printf("healthy 20 deg tilt recovery: largest estimate %.4f, %d saturated steps of 1 ms\n",
              static_cast<double>(worst), saturated);
  EXPECT_LE(worst, S(0.05));
  EXPECT_LT(tilt_deg(plant.state().attitude), S(0.1));
}

TYPED_TEST(AttitudeLoopTest, StatusFromEveryStageAndFiniteOutput) {
  using S = TypeParam;
  auto loop = this->tb.loop(this->tb.adaptive());
  const S nan = std::numeric_limits<S>::quiet_NaN();
  const Setpoint<S> sp{Quat<S>::Identity(), S(0)};
  const Vec3<S> level(S(0), S(0), -this->tb.vehicle.gravity_mps2);
  // Non-finite gyro: the filter holds (gyro_rejected), the law replaces omega (bad_state).
  StepResult<S> r = loop.step(ImuSample<S>{Vec3<S>(nan, S(0), S(0)), level, Vec3<S>::Zero(), false}, sp, S(1e-3));
  EXPECT_TRUE(quadftc::has(r.status, Status::gyro_rejected));
  EXPECT_TRUE(quadftc::has(r.status, Status::bad_state));
  EXPECT_TRUE(quadftc::all_finite(r.omega_sq) && quadftc::all_finite(r.pulse_width_us));
  // Zero accelerometer: correction skipped.
  r = loop.step(ImuSample<S>{Vec3<S>::Zero(), Vec3<S>::Zero(), Vec3<S>::Zero(), false}, sp, S(1e-3));
  EXPECT_TRUE(quadftc::has(r.status, Status::accel_rejected));
  // Bad dt: the filter and the adaptation reject it.
  r = loop.step(ImuSample<S>{Vec3<S>::Zero(), level, Vec3<S>::Zero(), false}, sp, S(0));
  EXPECT_TRUE(quadftc::has(r.status, Status::bad_dt));
  // A large attitude error saturates the rotors (roll/pitch authority ~0.061 N m).
  r = loop.step_state(VehicleState<S>{quadftc::from_euler_zyx<S>(S(1), S(0), S(0)), Vec3<S>::Zero(), S(0), S(0)}, sp,
                      S(1e-3));
  EXPECT_TRUE(quadftc::has(r.status, Status::rotor_saturated));
  EXPECT_NE(r.saturated, 0u);
  for (int s = 0; s < 4; ++s) {
    EXPECT_LE(r.speed(s), this->tb.vehicle.rotor_speed_max);
    EXPECT_GE(r.speed(s), this->tb.vehicle.rotor_speed_min);
  }
  EXPECT_EQ(loop.status(), Status::ok);
  EXPECT_EQ(loop.reset(), Status::ok);
  EXPECT_EQ(loop.controller().theta_rho_hat(), Vec4<S>::Zero());
}

// A level vehicle accelerating at a = (2, -1, 0) m/s^2 (on a cart: no rotation) measures the
// specific force R^T (a - (0, 0, g)) = (2, -1, -g). Without aiding the filter settles where
// that is gravity, tilted by atan(|a| / g) = 12.84 deg; given a (ImuSample::linear_accel_ned)
// it stays level. A non-finite a is refused (accel_rejected) and the step stays finite.
TYPED_TEST(AttitudeLoopTest, LinearAccelerationAidKeepsTheFilterLevel) {
  using S = TypeParam;
  const S g = this->tb.vehicle.gravity_mps2;
  const Vec3<S> a(S(2), S(-1), S(0));
  const Vec3<S> f(S(2), S(-1), -g);
  const Setpoint<S> sp{Quat<S>::Identity(), S(0)};
  auto plain = this->tb.loop(this->tb.nominal());
  auto aided = this->tb.loop(this->tb.nominal());
  ImuSample<S> imu{Vec3<S>::Zero(), f, Vec3<S>::Zero(), false};
  ImuSample<S> with_a = imu;
  with_a.linear_accel_ned = a;
  with_a.has_linear_accel = true;
  for (int i = 0; i < 10000; ++i) {
    (void)plain.step(imu, sp, S(1e-3));
    const StepResult<S> r = aided.step(with_a, sp, S(1e-3));
    ASSERT_FALSE(quadftc::has(r.status, Status::accel_rejected)) << i;
  }
  const S expected = std::atan(std::sqrt(S(5)) / g) * Constants<S>::rad_to_deg();
  EXPECT_NEAR(tilt_deg(plain.filter().attitude()), expected, S(0.05));
  EXPECT_LT(tilt_deg(aided.filter().attitude()), S(0.01));
  with_a.linear_accel_ned.y() = std::numeric_limits<S>::quiet_NaN();
  const StepResult<S> bad = aided.step(with_a, sp, S(1e-3));
  EXPECT_TRUE(quadftc::has(bad.status, Status::accel_rejected));
  EXPECT_TRUE(quadftc::all_finite(bad.attitude.coeffs()) && quadftc::all_finite(bad.omega_sq));
  EXPECT_LT(tilt_deg(aided.filter().attitude()), S(0.01));
}

// Rotor speeds measured with the sample (AttitudeLoop::step_measured, ESC telemetry) reach a
// law's fault estimator in place of its motor model: after 0.5 s of constant telemetry its
// filtered squared speeds are the telemetry's squares, not the commands'. Unusable telemetry
// (NaN, negative) is flagged bad_state and the model is used: the estimator keeps running
// (its clock advances) and its speeds follow the commands again. Both laws that carry the
// estimator (AdaptiveFtc, IndiAttitude with Estimation::fault_estimator); a law without one
// ignores the speeds, bad or not.
template <typename S, typename Loop>
void check_telemetry_reaches_the_estimator(Loop& loop) {
  const Setpoint<S> sp{Quat<S>::Identity(), S(0)};
  const ImuSample<S> imu{Vec3<S>::Zero(), Vec3<S>(S(0), S(0), -S(9.81)), Vec3<S>::Zero(), false};
  const Vec4<S> speed(S(9000), S(10000), S(11000), S(12000));
  // The estimator's filters start from the measured speeds (docs/theory.md §11.10: no deficit
  // known yet); held for 50 blend time constants, the report's speed ratio is measured over
  // commanded squared speed.
  StepResult<S> r = loop.step_measured(imu, speed, sp, S(1e-3));
  const auto& est = loop.controller().estimator();
  for (int s = 0; s < 4; ++s) {
    EXPECT_NEAR(est.filtered_omega_sq()(s), speed(s) * speed(s), S(1e-5) * speed(s) * speed(s)) << s;
  }
  for (int i = 0; i < 2500; ++i) {
    r = loop.step_measured(imu, speed, sp, S(1e-3));
    ASSERT_FALSE(quadftc::has(r.status, Status::bad_state)) << i;
  }
  for (int s = 0; s < 4; ++s) {
    EXPECT_NEAR(est.report().speed_ratio(s), speed(s) * speed(s) / r.omega_sq(s), S(0.01)) << s;
  }
  for (const S bad : {std::numeric_limits<S>::quiet_NaN(), S(-1)}) {
    Vec4<S> broken = speed;
    broken(2) = bad;
    const S before = est.report().time_s;
    for (int i = 0; i < 500; ++i) {
      r = loop.step_measured(imu, broken, sp, S(1e-3));
      // A reply that did not arrive: that rotor's model stands in, the others stay measured.
      ASSERT_TRUE(quadftc::has(r.status, Status::telemetry_missing)) << i;
      ASSERT_FALSE(quadftc::has(r.status, Status::bad_state | Status::estimator_held)) << i;
      ASSERT_EQ(est.report().telemetry_missing, 0b0100u) << i;
      ASSERT_TRUE(quadftc::all_finite(r.omega_sq)) << i;
    }
    EXPECT_NEAR(est.report().time_s - before, S(0.5), S(1e-3));
    for (int s = 0; s < 4; ++s) {
      EXPECT_NEAR(est.filtered_omega_sq()(s), r.omega_sq(s), S(0.02) * r.omega_sq(s)) << s;
    }
  }
}

TYPED_TEST(AttitudeLoopTest, RotorSpeedTelemetryFeedsTheFaultEstimator) {
  using S = TypeParam;
  auto adaptive = this->tb.loop(this->tb.adaptive());
  check_telemetry_reaches_the_estimator<S>(adaptive);
  auto indi = this->tb.loop(quadftc::IndiAttitude<S, quadftc::Estimation::fault_estimator>(
      this->tb.vehicle, quadftc::presets::tuned_indi<S>(), this->tb.M));
  check_telemetry_reaches_the_estimator<S>(indi);
  auto nominal = this->tb.loop(this->tb.nominal());
  const ImuSample<S> imu{Vec3<S>::Zero(), Vec3<S>(S(0), S(0), -S(9.81)), Vec3<S>::Zero(), false};
  const Vec4<S> nan = Vec4<S>::Constant(std::numeric_limits<S>::quiet_NaN());
  const StepResult<S> r = nominal.step_measured(imu, nan, Setpoint<S>{Quat<S>::Identity(), S(0)}, S(1e-3));
  EXPECT_FALSE(quadftc::has(r.status, Status::bad_state));
  EXPECT_TRUE(quadftc::all_finite(r.omega_sq));
}

// INDI's increment is taken relative to the rotors' present speeds (docs/theory.md §9). With
// telemetry its actuator filter sees the blend of §11.10: the measured speeds at once (the
// filter starts from them), the rotor model, which follows the command only, in the long run.
TYPED_TEST(AttitudeLoopTest, RotorSpeedTelemetryIsTheIndiActuatorState) {
  using S = TypeParam;
  const quadftc::IndiGains<S> gains = quadftc::presets::tuned_indi<S>();
  const Setpoint<S> sp{Quat<S>::Identity(), S(0)};
  const ImuSample<S> imu{Vec3<S>::Zero(), Vec3<S>(S(0), S(0), -S(9.81)), Vec3<S>::Zero(), false};
  const S dt = S(1e-3);
  const S g = S(1) - std::exp(-dt / gains.motor_time_constant_s);
  const Vec4<S> speed(S(9000), S(10000), S(11000), S(12000));
  const Vec4<S> speed_sq = speed.cwiseAbs2();
  auto measured = this->tb.loop(quadftc::IndiAttitude<S>(this->tb.vehicle, gains, this->tb.M));
  auto modelled = this->tb.loop(quadftc::IndiAttitude<S>(this->tb.vehicle, gains, this->tb.M));
  const Vec4<S> hover = modelled.controller().actuator_omega_sq().cwiseSqrt();
  StepResult<S> r = measured.step_measured(imu, speed, sp, dt);
  EXPECT_FALSE(quadftc::has(r.status, Status::bad_state));
  (void)modelled.step(imu, sp, dt);
  for (int s = 0; s < 4; ++s) {
    EXPECT_NEAR(measured.controller().actuator_filter().value(s), speed_sq(s), S(1e-5) * speed_sq(s)) << s;
    EXPECT_NEAR(modelled.controller().actuator_filter().value(s), hover(s) * hover(s), S(1e-5) * speed_sq(s)) << s;
    // The rotor model follows the applied command from hover, telemetry or not.
    const S want = hover(s) + g * (std::sqrt(r.omega_sq(s)) - hover(s));
    EXPECT_NEAR(measured.controller().actuator_omega_sq()(s), want * want, S(1e-4) * want * want) << s;
  }
  // The measured state moves the torque the law asks for.
  for (int i = 0; i < 10; ++i) {
    r = measured.step_measured(imu, speed, sp, dt);
    (void)modelled.step(imu, sp, dt);
  }
  EXPECT_GT((r.wrench - modelled.step(imu, sp, dt).wrench).template tail<3>().norm(), S(1e-3));
  // Held for 40 blend time constants, the measured speeds (here never what the rotors were
  // commanded) fade from the filter: it holds the model's squared speeds.
  for (int i = 0; i < 2000; ++i) (void)measured.step_measured(imu, speed, sp, dt);
  const Vec4<S> model_w = measured.controller().actuator_omega_sq();
  const Vec4<S> filtered = measured.controller().actuator_filter().value;
  EXPECT_LT((filtered - model_w).norm(), S(0.02) * (speed_sq - model_w).norm());
  // A reply that did not arrive: telemetry_missing, everything finite.
  Vec4<S> broken = speed;
  broken(1) = std::numeric_limits<S>::quiet_NaN();
  r = measured.step_measured(imu, broken, sp, dt);
  EXPECT_TRUE(quadftc::has(r.status, Status::telemetry_missing));
  EXPECT_FALSE(quadftc::has(r.status, Status::bad_state));
  EXPECT_TRUE(quadftc::all_finite(r.omega_sq));
  EXPECT_TRUE(quadftc::all_finite(measured.controller().actuator_filter().value));
}

TYPED_TEST(AttitudeLoopTest, ClippedGyroIsFlaggedAndItsMissedRotationAddedBack) {
  using S = TypeParam;
  const S range = S(2000) * Constants<S>::deg_to_rad();
  const Setpoint<S> sp{Quat<S>::Identity(), S(0)};
  const Vec3<S> level(S(0), S(0), -this->tb.vehicle.gravity_mps2);
  auto aware = AttitudeLoop<S, NominalBackstepping<S>>(this->tb.nominal(), quadftc::allocator_params(this->tb.vehicle),
                                                       this->tb.output, {}, range);
  auto unaware = this->tb.loop(this->tb.nominal());
  const ImuSample<S> clipped{Vec3<S>(range, S(0), S(0)), level, Vec3<S>::Zero(), false};
  const ImuSample<S> in_range{Vec3<S>(S(30), S(0), S(0)), level, Vec3<S>::Zero(), false};
  for (int k = 0; k < 50; ++k) {
    EXPECT_TRUE(quadftc::has(aware.step(clipped, sp, S(1e-3)).status, Status::gyro_saturated));
    EXPECT_FALSE(quadftc::has(unaware.step(clipped, sp, S(1e-3)).status, Status::gyro_saturated));
  }
  EXPECT_EQ(aware.gyro_clip().clipped(), 1u);
  // Both filters integrated the same clipped samples; on the first in-range sample the aware
  // loop first turns its estimate by the missed rotation, about body x (the only axis that
  // clipped; its size depends on the law's torque, checked in test_gyro_clip.cpp).
  const Quat<S> before = aware.filter().attitude();
  const StepResult<S> r = aware.step(in_range, sp, S(1e-3));
  (void)unaware.step(in_range, sp, S(1e-3));
  EXPECT_FALSE(quadftc::has(r.status, Status::gyro_saturated));
  EXPECT_EQ(aware.gyro_clip().clipped(), 0u);
  const Quat<S> turn = unaware.filter().attitude().conjugate() * aware.filter().attitude();
  const Eigen::AngleAxis<S> aa(turn);
  EXPECT_GT(aa.angle(), S(0.01));
  EXPECT_GT(std::abs(aa.axis().x()), S(0.99));
  EXPECT_GT(before.angularDistance(aware.filter().attitude()), S(0.01));
  // step_state() has no gyro sample: it never flags and never accumulates; reset() clears.
  const VehicleState<S> fast{Quat<S>::Identity(), Vec3<S>(range, S(0), S(0)), S(0), S(0)};
  EXPECT_FALSE(quadftc::has(aware.step_state(fast, sp, S(1e-3)).status, Status::gyro_saturated));
  EXPECT_EQ(aware.gyro_clip().clipped(), 0u);
  (void)aware.step(clipped, sp, S(1e-3));
  EXPECT_EQ(aware.reset(), Status::ok);
  EXPECT_EQ(aware.gyro_clip().clipped(), 0u);
}

TYPED_TEST(AttitudeLoopTest, StageHookSeesEveryStageInOrderAndChangesNothing) {
  using S = TypeParam;
  auto with = this->tb.loop(this->tb.adaptive());
  auto without = this->tb.loop(this->tb.adaptive());
  const Setpoint<S> sp{quadftc::from_euler_zyx<S>(S(0.1), S(-0.05), S(0)), S(0)};
  std::array<quadftc::Stage, 8> seen{};
  int count = 0;
  const auto hook = [&seen, &count](quadftc::Stage st) noexcept {
    if (count < 8) seen[static_cast<std::size_t>(count)] = st;
    ++count;
  };
  for (int k = 0; k < 20; ++k) {
    const ImuSample<S> imu{Vec3<S>(S(0.1) * static_cast<S>(k % 3), S(-0.2), S(0.05)),
                           Vec3<S>(S(0.3), S(-0.2), S(-9.7)), Vec3<S>::Zero(), false};
    count = 0;
    const StepResult<S> a = with.step(imu, sp, S(1e-3), S(0), S(0), hook);
    const StepResult<S> b = without.step(imu, sp, S(1e-3));
    ASSERT_EQ(count, 5);
    EXPECT_EQ(a.omega_sq, b.omega_sq);
    EXPECT_EQ(a.compare_ticks, b.compare_ticks);
    EXPECT_EQ(a.status, b.status);
  }
  const std::array<quadftc::Stage, 5> order{quadftc::Stage::filter, quadftc::Stage::law, quadftc::Stage::allocation,
                                            quadftc::Stage::adaptation, quadftc::Stage::output};
  for (std::size_t i = 0; i < order.size(); ++i) EXPECT_EQ(seen[i], order[i]) << i;
}

TYPED_TEST(AttitudeLoopTest, NoHeapInAnyStep) {
  using S = TypeParam;
  auto a = this->tb.loop(this->tb.adaptive());
  auto n = this->tb.loop(this->tb.nominal());
  auto p = this->tb.loop(this->tb.pid());
  const ImuSample<S> imu{Vec3<S>(S(0.1), S(-0.2), S(0.05)), Vec3<S>(S(0.3), S(-0.2), S(-9.7)),
                         Vec3<S>(S(0.2), S(0.01), S(0.4)), true};
  const Setpoint<S> sp{quadftc::from_euler_zyx<S>(S(0.2), S(0), S(0)), S(0)};
  const VehicleState<S> x{quadftc::from_euler_zyx<S>(S(0.1), S(0.1), S(0)), Vec3<S>(S(0.1), S(0), S(0)), S(0), S(0)};
  quadftc::test::NoHeap guard;
  S sink = S(0);
  for (int i = 0; i < 10; ++i) {
    sink += a.step(imu, sp, S(1e-3)).omega_sq.sum() + a.step_state(x, sp, S(1e-3)).omega_sq.sum();
    sink += n.step(imu, sp, S(1e-3)).omega_sq.sum() + n.step_state(x, sp, S(1e-3)).omega_sq.sum();
    sink += p.step(imu, sp, S(1e-3)).omega_sq.sum() + p.step_state(x, sp, S(1e-3)).omega_sq.sum();
  }
  EXPECT_TRUE(std::isfinite(sink));
  EXPECT_EQ(guard.allocations(), 0u);
}

// The RAM target (docs/theory.md §8): controller + filter state <= 256 B in float. Met by the nominal
// and PID controllers; the adaptive controller holds two 4 x 4 matrices (M for the
// regressor, the cached B_hat for allocation) on top of the law, so it is checked against
// its own composition instead and the miss is reported (docs/theory.md).
TEST(AttitudeLoopSize, StateBytesInFloat) {
  using S = float;
  const std::size_t filter = sizeof(quadftc::Madgwick<S>);
  const std::size_t nominal = sizeof(NominalBackstepping<S>);
  const std::size_t adaptive = sizeof(AdaptiveFtc<S>);
  const std::size_t pid = sizeof(PidAttitude<S>);
  const std::size_t law = sizeof(quadftc::BacksteppingLaw<S>);
  std::printf("float sizes [B]: Madgwick %zu, BacksteppingLaw %zu, NominalBackstepping %zu, AdaptiveFtc %zu, "
              "PidAttitude %zu, AttitudeLoop<adaptive> %zu, StepResult %zu\n",
              filter, law, nominal, adaptive, pid, sizeof(AttitudeLoop<S, AdaptiveFtc<S>>), sizeof(StepResult<S>));
  EXPECT_LE(nominal + filter, 256u);
  EXPECT_LE(pid + filter, 256u);
  // law + M + B_hat + theta_rho, theta_kappa, sigma_rho, sigma_kappa + bounds/options/status.
  // ... plus the fault estimator it carries (fault_estimator.hpp) and the composite weights.
  EXPECT_LE(adaptive, law + 2 * sizeof(Mat4<S>) + 4 * sizeof(Vec4<S>) + 32u + sizeof(quadftc::FaultEstimator<S>) +
                          sizeof(quadftc::AdaptiveOptions<S>));
}

}  // namespace
