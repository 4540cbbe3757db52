// Adversarial closed loop (docs/reliability.md): the simulated testbed (float, tuned presets,
// attitude mode, rotor 1 at alpha = beta = 0.8 from t = 1 s) under IMU dropouts (samples
// held, or NaN, for 10-100 ms), gyro saturation at the MPU-9250's +-2000 deg/s range
// after a rate disturbance, and a rotor stuck at its current speed. For the adaptive,
// nominal and PID laws: no value of any stage is ever non-finite, no command leaves the
// rotor limits, the bad data is flagged, and once the fault clears the attitude returns
// to the 2 deg band of the metrics (sim/metrics.hpp) and the filter estimate is unit again.

#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <limits>
#include <string>

#include "quadftc/adaptive_ftc.hpp"
#include "quadftc/backstepping.hpp"
#include "quadftc/mixer.hpp"
#include "quadftc/pid.hpp"
#include "quadftc/presets.hpp"
#include "quadftc/madgwick.hpp"
#include "quadftc/allocation.hpp"
#include "quadftc/rotor_output.hpp"
#include "quadftc/sim/closed_loop.hpp"
#include "quadftc/sim/controllers.hpp"
#include "test_support.hpp"

namespace {

using S = float;
using quadftc::Status;
using quadftc::Vec3;
using quadftc::Vec4;
using quadftc::sim::ImuMeasurement;

constexpr S kFaultTime = S(1);
constexpr S kEventTime = S(3);   // when the adversarial event starts
constexpr S kDuration = S(9);    // >= 5 s after every event for the recovery check
constexpr S kGyroRange = S(2000) * quadftc::Constants<S>::pi() / S(180);  // MPU-9250 FS_SEL = 3

quadftc::sim::SimConfig<S> config(S duration_s = kDuration) {
  auto sc = quadftc::sim::make_scenario<S>(quadftc::sim::ScenarioId::exp1, kFaultTime, duration_s);
  return quadftc::sim::default_config<S>(sc, 7u);
}

/// IMU samples replaced for [start, start + length): held at the last good sample, or NaN.
struct Dropout {
  S start_s = S(0);
  S length_s = S(0);
  bool nan = false;
  mutable ImuMeasurement<S> last{};
  void operator()(ImuMeasurement<S>& m, S t) const noexcept {
    if (t >= start_s && t < start_s + length_s) {
      if (nan) {
        const S q = std::numeric_limits<S>::quiet_NaN();
        m.gyro_rad_s.setConstant(q);
        m.accel_mps2.setConstant(q);
        m.mag_ut.setConstant(q);
      } else {
        m = last;
      }
    } else {
      last = m;
    }
  }
};

/// The gyro clips at +-2000 deg/s, as the MPU-9250 does at its widest range (the IMU model
/// does this itself when told the range; this hook clips for a loop that is not told it).
struct GyroClip {
  void operator()(ImuMeasurement<S>& m, S /*t*/) const noexcept {
    for (int i = 0; i < 3; ++i) m.gyro_rad_s(i) = quadftc::clamp(m.gyro_rad_s(i), -kGyroRange, kGyroRange);
  }
};

/// Rotor `rotor` holds the speed it had at start_s for length_s (ESC or motor stuck).
struct StuckRotor {
  int rotor = 0;
  S start_s = S(0);
  S length_s = S(0);
  mutable S held_sq = S(-1);
  template <class PlantT>
  void operator()(Vec4<S>& omega_sq, const PlantT& plant, S t) const noexcept {
    if (t >= start_s && t < start_s + length_s) {
      if (held_sq < S(0)) {
        const S w = plant.rotors().speed()(rotor);
        held_sq = w * w;
      }
      omega_sq(rotor) = held_sq;
    }
  }
};


struct Nominal {
  static auto make() { return quadftc::sim::make_nominal<S>(false, false); }
  static constexpr const char* name = "nominal";
};
struct Adaptive {
  static auto make() { return quadftc::sim::make_adaptive<S>(false, false); }
  static constexpr const char* name = "adaptive";
};
/// The library's default adaptive law (AdaptationMethod::automatic: composite, since
/// AdaptiveFtc<S> carries the fault estimator).
struct Composite {
  static auto make() {
    const auto v = quadftc::presets::paper_testbed<S>();
    return quadftc::AdaptiveFtc<S>(v, quadftc::presets::tuned_gains<S>(), quadftc::presets::tuned_adaptation<S>(),
                                   quadftc::plus_mixer<S>(v), quadftc::sim::law_options<S>(false));
  }
  static constexpr const char* name = "composite";
};
struct Pid {
  static auto make() {
    const auto v = quadftc::presets::paper_testbed<S>();
    return quadftc::PidAttitude<S>(v, quadftc::presets::tuned_pid<S>(), quadftc::plus_mixer<S>(v),
                                   quadftc::sim::law_options<S>(false));
  }
  static constexpr const char* name = "PID";
};

template <typename Law>
class Adversarial : public ::testing::Test {
 protected:
  using Controller = decltype(Law::make());
  using Loop = quadftc::sim::ClosedLoop<S, Controller>;

  /// Whether this law holds the 2 deg band after the rotor-1 fault at all (the nominal law
  /// does not: without adaptation or integral action it keeps a tilt offset, see the
  /// campaign). For it, the check is the same run without the adversarial event.
  static bool holds_band() { return std::string(Law::name) != "nominal"; }

  void expect_healthy_end(const Loop& loop, const std::string& what, S reference_deg) {
    SCOPED_TRACE(std::string(Law::name) + ": " + what);
    EXPECT_FALSE(loop.ever_non_finite());
    EXPECT_FALSE(loop.ever_out_of_limits());
    EXPECT_FALSE(loop.metrics().diverged());
    const auto& q = loop.filter().attitude();
    EXPECT_NEAR(static_cast<double>(q.norm()), 1.0, 1e-5);
    if (holds_band()) {
      EXPECT_TRUE(loop.metrics().recovered()) << "final tilt " << loop.last_tilt_deg() << " deg";
    } else {
      // Back to the steady tilt offset of the undisturbed run (final tilt, to 1 deg).
      EXPECT_NEAR(static_cast<double>(loop.last_tilt_deg()), static_cast<double>(reference_deg), 1.0);
    }
  }

  /// Final tilt of the same run without the adversarial event [deg].
  S undisturbed_final_tilt() {
    Loop loop(config(), Law::make());
    loop.run_until(kDuration);
    EXPECT_FALSE(loop.ever_non_finite());
    return loop.last_tilt_deg();
  }
};

using Laws = ::testing::Types<Adaptive, Composite, Nominal, Pid>;
TYPED_TEST_SUITE(Adversarial, Laws, );

TYPED_TEST(Adversarial, HeldImuSamplesFor10To100Ms) {
  const S ref = this->undisturbed_final_tilt();
  for (const S len : {S(0.01), S(0.05), S(0.1)}) {
    typename TestFixture::Loop loop(config(), TypeParam::make());
    loop.run_until(kDuration, Dropout{kEventTime, len, false});
    this->expect_healthy_end(loop, "held " + std::to_string(len) + " s", ref);
  }
}

TYPED_TEST(Adversarial, NanImuSamplesFor10To100MsAreRejectedAndDoNotPoison) {
  const S ref = this->undisturbed_final_tilt();
  for (const S len : {S(0.01), S(0.05), S(0.1)}) {
    typename TestFixture::Loop loop(config(), TypeParam::make());
    loop.run_until(kDuration, Dropout{kEventTime, len, true});
    this->expect_healthy_end(loop, "NaN " + std::to_string(len) + " s", ref);
    EXPECT_TRUE(quadftc::has(loop.status(), Status::gyro_rejected));
    EXPECT_TRUE(quadftc::has(loop.status(), Status::bad_state));
  }
}

TYPED_TEST(Adversarial, GyroSaturatedAtTwoThousandDegPerSecond) {
  // Roll-rate kicks beyond the range (2,300, 3,400 and 4,600 deg/s). The IMU model clips at
  // 2000 deg/s (sim/imu.hpp); the loop, told the range, flags gyro_saturated and rebuilds
  // the rotation the clip hid from the torque it applied (gyro_clip.hpp). The vehicle
  // tumbles (tilt above 60 deg, "diverged" in the metrics' sense), so the check is the end:
  // back in the 2 deg band for the last 5 s of a 12 s window, estimate within 3 deg of the
  // truth. The nominal law and PID allocate with the healthy B while rotor 1 is at 0.8, so
  // their torque model (and the rebuilt rotation) is off: PID is held to the band for the
  // 40 and 60 rad/s kicks only, the nominal law (no band under the fault, see above) to its
  // undisturbed final tilt. Measured values: docs/reliability.md.
  constexpr S kWindow = S(12);
  constexpr S kBandFrom = kEventTime + kWindow - S(5);
  const bool adaptive = std::string(TypeParam::name) == "adaptive" || std::string(TypeParam::name) == "composite";
  const bool nominal = std::string(TypeParam::name) == "nominal";
  S ref = S(0);
  if (nominal) {
    typename TestFixture::Loop loop(config(kEventTime + kWindow), TypeParam::make());
    loop.run_until(kEventTime + kWindow);
    ref = loop.last_tilt_deg();
  }
  for (const S rate : {S(40), S(60), S(80)}) {
    typename TestFixture::Loop loop(config(kEventTime + kWindow), TypeParam::make());
    loop.run_until(kEventTime);
    loop.disturb_body_rate(Vec3<S>(rate, S(0), S(0)));
    S last_outside_s = kEventTime;
    while (loop.time_s() < kEventTime + kWindow - S(5e-4)) {
      (void)loop.step();
      if (loop.last_tilt_deg() > S(2)) last_outside_s = loop.time_s();
    }
    const quadftc::Quat<S> truth = loop.plant().state().attitude;
    const S est_err = quadftc::Constants<S>::rad_to_deg() * truth.angularDistance(loop.filter().attitude());
    SCOPED_TRACE(std::string(TypeParam::name) + ": kick " + std::to_string(rate) + " rad/s");
    std::printf("%s kick %.0f rad/s: back in the 2 deg band from %.2f s after the kick, final tilt %.2f deg, "
                "estimate error %.2f deg\n",
                TypeParam::name, static_cast<double>(rate), static_cast<double>(last_outside_s - kEventTime),
                static_cast<double>(loop.last_tilt_deg()), static_cast<double>(est_err));
    EXPECT_FALSE(loop.ever_non_finite());
    EXPECT_FALSE(loop.ever_out_of_limits());
    EXPECT_TRUE(quadftc::has(loop.status(), Status::gyro_saturated));
    EXPECT_NEAR(static_cast<double>(loop.filter().attitude().norm()), 1.0, 1e-5);
    if (adaptive || (!nominal && rate <= S(60))) {
      EXPECT_LE(last_outside_s, kBandFrom);
      EXPECT_LT(est_err, S(3));
    } else if (nominal && rate <= S(60)) {
      EXPECT_NEAR(static_cast<double>(loop.last_tilt_deg()), static_cast<double>(ref), 1.0);
    }
  }
}

TEST(AdversarialAblation, WithoutTheRangeTheClippedTumbleLosesTheAttitude) {
  // The same 60 rad/s kick with the loop not told the range (the sensor still clips): the
  // estimate falls behind by the hidden rotation and never gets it back, which is what
  // the test above would see without gyro_clip.hpp.
  auto cfg = config(kEventTime + S(12));
  cfg.imu.gyro_range_rad_s = S(0);
  quadftc::sim::ClosedLoop<S, decltype(Adaptive::make())> loop(cfg, Adaptive::make());
  loop.run_until(kEventTime, GyroClip{});
  loop.disturb_body_rate(Vec3<S>(S(60), S(0), S(0)));
  loop.run_until(kEventTime + S(12), GyroClip{});
  const S est_err =
      quadftc::Constants<S>::rad_to_deg() * loop.plant().state().attitude.angularDistance(loop.filter().attitude());
  std::printf("adaptive kick 60 rad/s, loop not told the range: final tilt %.2f deg, estimate error %.2f deg\n",
              static_cast<double>(loop.last_tilt_deg()), static_cast<double>(est_err));
  EXPECT_FALSE(quadftc::has(loop.status(), Status::gyro_saturated));
  EXPECT_FALSE(loop.ever_non_finite());
  EXPECT_GT(est_err, S(90));
}

TYPED_TEST(Adversarial, RotorStuckAtItsCurrentSpeedThenReleased) {
  const S ref = this->undisturbed_final_tilt();
  for (const int rotor : {0, 1}) {
    for (const S len : {S(0.1), S(0.5)}) {
      typename TestFixture::Loop loop(config(), TypeParam::make());
      // A tilt disturbance first, so the rotors are not at hover when one sticks.
      loop.run_until(kEventTime);
      loop.disturb_body_rate(Vec3<S>(S(3), S(-2), S(1)));
      loop.run_until(kDuration, quadftc::sim::NoImuHook{}, StuckRotor{rotor, kEventTime + S(0.02), len});
      this->expect_healthy_end(loop, "rotor " + std::to_string(rotor + 1) + " stuck " + std::to_string(len) + " s",
                               ref);
    }
  }
}


// ---------------------------------------------------------------------------------------
// The bad-input contract of docs/reliability.md, one public step at a time (float).

TEST(BadInputContract, MadgwickRejectsBadDtGyroAndAccelWithoutPoisoningLaterSteps) {
  quadftc::Madgwick<S> f;
  const Vec3<S> gyro(S(0.1), S(-0.2), S(0.05)), accel(S(0), S(0), S(-9.81));
  ASSERT_EQ(f.update_imu(gyro, accel, S(0.001)), Status::ok);
  const quadftc::Quat<S> before = f.attitude();
  for (const S dt : {S(0), S(-1e-3), std::numeric_limits<S>::quiet_NaN(), S(0.5), std::numeric_limits<S>::infinity()}) {
    EXPECT_EQ(f.update_imu(gyro, accel, dt), Status::bad_dt) << dt;
    EXPECT_EQ(f.attitude().coeffs(), before.coeffs());
  }
  const S nan = std::numeric_limits<S>::quiet_NaN();
  EXPECT_TRUE(quadftc::has(f.update_imu(Vec3<S>(nan, S(0), S(0)), accel, S(0.001)), Status::gyro_rejected));
  EXPECT_TRUE(quadftc::has(f.update_imu(Vec3<S>::Constant(S(1e30)), accel, S(0.001)), Status::gyro_rejected));
  EXPECT_EQ(f.attitude().coeffs(), before.coeffs());
  // Zero, NaN and huge accelerometer samples: gyro-only step, flagged.
  for (const Vec3<S>& bad : {Vec3<S>::Zero().eval(), Vec3<S>::Constant(nan).eval(), Vec3<S>::Constant(S(1e30)).eval()}) {
    EXPECT_TRUE(quadftc::has(f.update_imu(gyro, bad, S(0.001)), Status::accel_rejected));
    EXPECT_NEAR(static_cast<double>(f.attitude().norm()), 1.0, 1e-6);
  }
  // A zero magnetometer: mag_rejected, the accel correction still runs.
  EXPECT_EQ(f.update_marg(gyro, accel, Vec3<S>::Zero(), S(0.001)), Status::mag_rejected);
  // Non-finite and zero-norm resets fall back to the identity.
  EXPECT_EQ(f.reset(quadftc::Quat<S>(nan, S(0), S(0), S(0))), Status::bad_state);
  EXPECT_EQ(f.attitude().coeffs(), quadftc::Quat<S>::Identity().coeffs());
  EXPECT_EQ(f.reset(quadftc::Quat<S>(S(0), S(0), S(0), S(0))), Status::bad_state);
  EXPECT_EQ(f.reset(quadftc::Quat<S>(S(2), S(0), S(0), S(0))), Status::ok);  // normalised
  EXPECT_NEAR(static_cast<double>(f.attitude().norm()), 1.0, 1e-6);
  // Later good samples behave as from a clean filter with the same state.
  quadftc::Madgwick<S> clean;
  (void)clean.reset(f.attitude());
  EXPECT_EQ(f.update_imu(gyro, accel, S(0.001)), clean.update_imu(gyro, accel, S(0.001)));
  EXPECT_EQ(f.attitude().coeffs(), clean.attitude().coeffs());
}

TEST(BadInputContract, LawsSanitiseStateAndSetpointAndStayFinite) {
  const auto v = quadftc::presets::paper_testbed<S>();
  auto law = quadftc::sim::make_adaptive<S>(false, false);
  const S nan = std::numeric_limits<S>::quiet_NaN();
  const quadftc::Quat<S> q = quadftc::from_euler_zyx<S>(S(0.2), S(-0.1), S(0.3));
  const quadftc::VehicleState<S> good{q, Vec3<S>(S(0.5), S(0), S(-0.2)), S(0), S(0)};
  const quadftc::Setpoint<S> level{quadftc::Quat<S>::Identity(), S(0)};
  const auto ref = law.compute(good, level);
  EXPECT_EQ(ref.status, Status::ok);
  // Non-unit q: normalised and flagged; the same wrench as the unit q.
  quadftc::VehicleState<S> scaled = good;
  scaled.attitude.coeffs() *= S(3);
  const auto o1 = law.compute(scaled, level);
  EXPECT_TRUE(quadftc::has(o1.status, Status::bad_state));
  EXPECT_LE((o1.wrench - ref.wrench).norm(), S(1e-5) * ref.wrench.norm());
  // NaN q: replaced by the setpoint (zero attitude error); NaN omega: replaced by 0.
  quadftc::VehicleState<S> bad = good;
  bad.attitude = quadftc::Quat<S>(nan, S(0), S(0), S(0));
  bad.body_rate_rad_s(1) = nan;
  const auto o2 = law.compute(bad, level);
  EXPECT_TRUE(quadftc::has(o2.status, Status::bad_state));
  EXPECT_TRUE(quadftc::all_finite(o2.wrench));
  EXPECT_NEAR(static_cast<double>(o2.wrench(0)), static_cast<double>(v.mass_kg * v.gravity_mps2), 1e-5);
  EXPECT_LE(o2.wrench.tail<3>().norm(), S(0));
  // Huge omega: the hover wrench, flagged.
  quadftc::VehicleState<S> fast = good;
  fast.body_rate_rad_s.setConstant(S(1e30));
  const auto o3 = law.compute(fast, level);
  EXPECT_TRUE(quadftc::has(o3.status, Status::bad_state));
  EXPECT_TRUE(quadftc::all_finite(o3.wrench) && quadftc::all_finite(o3.z));
  // Zero-norm and NaN setpoints: identity, flagged.
  for (const quadftc::Quat<S>& qd : {quadftc::Quat<S>(S(0), S(0), S(0), S(0)), quadftc::Quat<S>(nan, nan, S(0), S(0))}) {
    const auto o4 = law.compute(good, quadftc::Setpoint<S>{qd, S(0)});
    EXPECT_TRUE(quadftc::has(o4.status, Status::bad_setpoint));
    EXPECT_LE((o4.wrench - ref.wrench).norm(), S(1e-5) * ref.wrench.norm());
  }
  // Upside down: R33 floored, flagged, finite.
  quadftc::VehicleState<S> inverted = good;
  inverted.attitude = quadftc::from_euler_zyx<S>(S(3.1), S(0), S(0));
  const auto o5 = law.compute(inverted, level);
  EXPECT_TRUE(quadftc::has(o5.status, Status::tilt_limited));
  EXPECT_TRUE(quadftc::all_finite(o5.wrench));
}

TEST(BadInputContract, ConstructionRefusesNonPositiveParameters) {
  auto v = quadftc::presets::paper_testbed<S>();
  v.inertia_kgm2[1] = S(0);
  v.mass_kg = S(-1);
  auto g = quadftc::presets::tuned_gains<S>();
  g.k[2] = std::numeric_limits<S>::quiet_NaN();
  const quadftc::NominalBackstepping<S> nominal(v, g, quadftc::plus_mixer(quadftc::presets::paper_testbed<S>()));
  EXPECT_EQ(nominal.status(), Status::bad_params);
  // Refused, not replaced by the testbed's values (docs/design.md §10).
  EXPECT_NE(nominal.law().mass_kg(), quadftc::presets::paper_testbed<S>().mass_kg);
  EXPECT_NE(nominal.law().inertia_kgm2()(1), quadftc::presets::paper_testbed<S>().inertia_kgm2[1]);
  auto a = quadftc::presets::tuned_adaptation<S>();
  a.theta_max = S(1);  // would let a column of B_hat vanish
  EXPECT_EQ(a.validate(), quadftc::AdaptationGainsField::theta_max);
  const quadftc::AdaptiveFtc<S> adaptive(quadftc::presets::paper_testbed<S>(), quadftc::presets::tuned_gains<S>(), a,
                                         quadftc::plus_mixer(quadftc::presets::paper_testbed<S>()));
  EXPECT_EQ(adaptive.status(), Status::bad_params);
  EXPECT_LT(adaptive.theta_max(), S(1));
}

TEST(BadInputContract, AdaptationRejectsBadDtAndAllocationAndOutputStayInRange) {
  const auto v = quadftc::presets::paper_testbed<S>();
  auto law = quadftc::sim::make_adaptive<S>(false, false);
  const quadftc::Allocator<S> alloc(quadftc::allocator_params(v));
  const quadftc::VehicleState<S> x{quadftc::from_euler_zyx<S>(S(0.2), S(0), S(0)), Vec3<S>::Zero(), S(0), S(0)};
  const auto out = law.compute(x, quadftc::Setpoint<S>{quadftc::Quat<S>::Identity(), S(0)});
  const auto a = alloc.allocate(law.effectiveness(), out.wrench);
  const Vec4<S> before = law.theta_rho_hat();
  for (const S dt : {S(0), S(-1), std::numeric_limits<S>::quiet_NaN(), S(1)}) {
    EXPECT_EQ(law.adapt(out, a, dt), Status::bad_dt) << dt;
    EXPECT_EQ(law.theta_rho_hat(), before);
  }
  // Non-finite wrench: replaced, flagged, in the rotor range.
  const S nan = std::numeric_limits<S>::quiet_NaN();
  const auto bad = alloc.allocate(law.effectiveness(), Vec4<S>(nan, S(0), std::numeric_limits<S>::infinity(), S(0)));
  EXPECT_TRUE(quadftc::has(bad.status, Status::bad_demand));
  EXPECT_TRUE((bad.omega_sq.array() >= S(0)).all() && (bad.omega_sq.array() <= S(14000) * S(14000)).all());
  // Rotor output: NaN and negative squared speeds give the minimum, huge ones the maximum.
  const quadftc::RotorOutput<S> rotors(quadftc::presets::paper_pwm<S>(), v);
  const auto c = rotors.command<4>(Vec4<S>(nan, S(-5), S(1e30), S(1e8)));
  EXPECT_TRUE(quadftc::has(c.status, Status::bad_command | Status::output_clamped));
  EXPECT_EQ(c.speed(0), S(0));
  EXPECT_EQ(c.speed(1), S(0));
  EXPECT_EQ(c.speed(2), S(14000));
  EXPECT_EQ(c.clamped, 0x7u);
}

TEST(BadInputContract, FiniteSumTestIsTrueOnlyWhenEveryEntryIsFinite) {
  // detail::all_finite_sum, the one-test finiteness check of the hot paths: against
  // std::isfinite per entry, on every placement of NaN, +inf and -inf (one or two of them,
  // so +inf and -inf also meet) among finite entries; false, never true, when finite entries
  // sum past the largest float.
  const S nan = std::numeric_limits<S>::quiet_NaN();
  const S inf = std::numeric_limits<S>::infinity();
  const S big = std::numeric_limits<S>::max();
  const std::array<S, 6> values{S(0), S(-3.5), S(1e30), nan, inf, -inf};
  int checked = 0, non_finite = 0;
  for (std::size_t a = 0; a < values.size(); ++a) {
    for (std::size_t b = 0; b < values.size(); ++b) {
      for (int slot_a = 0; slot_a < 4; ++slot_a) {
        for (int slot_b = 0; slot_b < 4; ++slot_b) {
          Vec4<S> x(S(2), S(-7), S(0.25), S(1e6));
          x(slot_a) = values[a];
          x(slot_b) = values[b];
          const bool finite = std::isfinite(x(0)) && std::isfinite(x(1)) && std::isfinite(x(2)) && std::isfinite(x(3));
          EXPECT_EQ(quadftc::detail::all_finite_sum(x), finite) << a << " " << b << " " << slot_a << " " << slot_b;
          non_finite += finite ? 0 : 1;
          ++checked;
        }
      }
    }
  }
  EXPECT_EQ(checked, 576);
  EXPECT_GT(non_finite, 300);
  EXPECT_TRUE(quadftc::detail::all_finite_sum(Vec3<S>(big, S(-1), -big)));
  EXPECT_FALSE(quadftc::detail::all_finite_sum(Vec3<S>(big, big, S(0))));  // the overflowed sum: safe side
}

}  // namespace
