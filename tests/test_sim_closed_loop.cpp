// Tests of the scenario-level features of sim/closed_loop.hpp: the setpoint schedule
// (interpolation by hand, and the loop tracks it), the altitude loss of every run (a
// 30 % heavier plant in attitude mode sinks at g (1 - 1/1.3), worked out by hand), and the
// bounded rms window of the metrics.

#include "quadftc/sim/closed_loop.hpp"

#include <cmath>
#include <limits>

#include "quadftc/presets.hpp"
#include "test_support.hpp"

namespace {

using quadftc::test::per_type;
using quadftc::sim::SetpointKnot;
using quadftc::sim::SetpointSchedule;

template <typename Scalar>
class SimClosedLoopTest : public ::testing::Test {};
TYPED_TEST_SUITE(SimClosedLoopTest, quadftc::test::Scalars, quadftc::test::ScalarNames);

template <typename S>
quadftc::sim::Scenario<S> hover_scenario(S duration_s) {
  quadftc::sim::Scenario<S> sc{};
  sc.name = "hover";
  sc.duration_s = duration_s;
  return sc;  // no fault (fault time infinity), level, level setpoint
}

TYPED_TEST(SimClosedLoopTest, SetpointScheduleInterpolatesKnots) {
  using S = TypeParam;
  SetpointSchedule<S> sp;
  EXPECT_TRUE(sp.empty());
  const S d2r = quadftc::Constants<S>::deg_to_rad();
  // Level until 1 s, roll ramp to 10 deg at 2 s, step back to level at 3 s, z to -1 m at 5 s.
  sp.knots[0] = SetpointKnot<S>{S(1), S(0), S(0), S(0), S(0)};
  sp.knots[1] = SetpointKnot<S>{S(2), S(10) * d2r, S(0), S(0), S(0)};
  sp.knots[2] = SetpointKnot<S>{S(3), S(10) * d2r, S(0), S(0), S(0)};
  sp.knots[3] = SetpointKnot<S>{S(3), S(0), S(0), S(0), S(0)};
  sp.knots[4] = SetpointKnot<S>{S(5), S(0), S(0), S(0), S(-1)};
  sp.knot_count = 5;
  EXPECT_EQ(sp.knot_at(S(0.5)).roll_rad, S(0));
  EXPECT_NEAR(sp.knot_at(S(1.5)).roll_rad, S(5) * d2r, per_type<S>(1e-6, 1e-14));
  EXPECT_NEAR(sp.knot_at(S(2.5)).roll_rad, S(10) * d2r, per_type<S>(1e-6, 1e-14));
  EXPECT_EQ(sp.knot_at(S(3)).roll_rad, S(0));
  EXPECT_NEAR(sp.knot_at(S(4)).position_z_m, S(-0.5), per_type<S>(1e-6, 1e-14));
  EXPECT_EQ(sp.knot_at(S(50)).position_z_m, S(-1));
  // at(): q_d from the Euler angles (roll 5 deg: (cos 2.5 deg, sin 2.5 deg, 0, 0)).
  const auto q = sp.at(S(1.5)).attitude;
  EXPECT_NEAR(q.w(), std::cos(S(2.5) * d2r), per_type<S>(1e-6, 1e-14));
  EXPECT_NEAR(q.x(), std::sin(S(2.5) * d2r), per_type<S>(1e-6, 1e-14));
}

// The schedule's feed-forward against numerical derivatives of its own q_d(t): omega_d from
// the central difference 2 vec(q_d(t - h)^* q_d(t + h)) / (2 h), its derivative from the
// central difference of omega_d, inside a segment where roll, pitch and yaw all move.
TYPED_TEST(SimClosedLoopTest, SetpointFeedForwardIsTheDerivativeOfTheSchedule) {
  using S = TypeParam;
  SetpointSchedule<S> sp;
  sp.knots[0] = SetpointKnot<S>{S(1), S(0.1), S(-0.2), S(0.3), S(0)};
  sp.knots[1] = SetpointKnot<S>{S(3), S(0.6), S(0.4), S(-0.9), S(0)};
  sp.knot_count = 2;
  const S h = quadftc::test::per_type<S>(2e-3, 1e-5);
  for (const S t : {S(1.3), S(2), S(2.8)}) {
    const quadftc::Setpoint<S> x = sp.at(t);
    const quadftc::Quat<S> dq = sp.at(t - h).attitude.conjugate() * sp.at(t + h).attitude;
    EXPECT_LE((dq.vec() / h - x.body_rate_rad_s).norm(), per_type<S>(1e-3, 1e-8)) << t;
    const quadftc::Vec3<S> a = (sp.at(t + h).body_rate_rad_s - sp.at(t - h).body_rate_rad_s) / (S(2) * h);
    EXPECT_LE((a - x.body_accel_rad_s2).norm(), per_type<S>(2e-3, 1e-7)) << t;
    EXPECT_GT(x.body_accel_rad_s2.norm(), S(0.05));  // not a trivial zero
    // Off: the same q_d, no rates.
    const quadftc::Setpoint<S> off = sp.at(t, false);
    EXPECT_EQ(off.attitude.coeffs(), x.attitude.coeffs());
    EXPECT_EQ(off.body_rate_rad_s.norm(), S(0));
    EXPECT_EQ(off.body_accel_rad_s2.norm(), S(0));
  }
  // Before the first knot and after the last: hold, no rates.
  EXPECT_EQ(sp.at(S(0.5)).body_rate_rad_s.norm(), S(0));
  EXPECT_EQ(sp.at(S(4)).body_rate_rad_s.norm(), S(0));
}

// The 10 deg/s roll ramp of the campaign's manoeuvre: with the feed-forward the nominal law
// follows it with a fraction of the lag it has without (regulation to the moving q_d lags by
// about omega_d / d).
TYPED_TEST(SimClosedLoopTest, FeedForwardRemovesTheRampLag) {
  using S = TypeParam;
  auto sc = hover_scenario<S>(S(2));
  const S d2r = quadftc::Constants<S>::deg_to_rad();
  sc.setpoint.knots[0] = SetpointKnot<S>{S(0.5), S(0), S(0), S(0), S(0)};
  sc.setpoint.knots[1] = SetpointKnot<S>{S(1.5), S(10) * d2r, S(0), S(0), S(0)};
  sc.setpoint.knot_count = 2;
  S lag[2] = {S(0), S(0)};  // mean signed roll error [deg] (the sensor noise averages out)
  for (int ff = 0; ff < 2; ++ff) {
    auto cfg = quadftc::sim::default_config<S>(sc, 3u);
    cfg.reference_feed_forward = ff == 1;
    quadftc::sim::ClosedLoop<S, quadftc::NominalBackstepping<S>> loop(cfg, quadftc::sim::make_nominal<S>(false, false));
    loop.run_until(S(1.0));
    for (int i = 0; i < 400; ++i) {  // t in [1.0, 1.4]: mid-ramp, past the start transient
      (void)loop.step();
      const quadftc::Quat<S> d = loop.setpoint().attitude.conjugate() * loop.plant().state().attitude;
      lag[ff] += S(2) * d.x() * (d.w() < S(0) ? S(-1) : S(1)) / d2r / S(400);
    }
  }
  // Without: at least the rigid-body lag r_1 = -omega_d / (d + c2 / k) of the steady ramp,
  // 2 r_1 = -0.62 deg with the tuned preset (d = 31, c2 = 16, k = 16 on roll, omega_d =
  // 10 deg/s); the motors and the filter add to it.
  EXPECT_LT(lag[0], S(-0.6));
  EXPECT_LT(std::abs(lag[1]), S(0.25) * std::abs(lag[0])) << lag[1] << " " << lag[0];
}

// In the roll manoeuvre (altitude hold, so the vehicle accelerates sideways while tilted) the
// accelerometer, which measures mostly thrust along body z, pulls the unaided filter toward
// level; fed the plant's acceleration (SimConfig::aided_attitude) the filter's tilt error
// drops to the accelerometer-bias floor (2.5 mg residual: 0.14 deg).
TYPED_TEST(SimClosedLoopTest, AidedAttitudeRemovesTheManoeuvreFilterError) {
  using S = TypeParam;
  auto sc = hover_scenario<S>(S(5));
  const S d2r = quadftc::Constants<S>::deg_to_rad();
  sc.setpoint.knots[0] = SetpointKnot<S>{S(1), S(0), S(0), S(0), S(0)};
  sc.setpoint.knots[1] = SetpointKnot<S>{S(2), S(10) * d2r, S(0), S(0), S(0)};
  sc.setpoint.knots[2] = SetpointKnot<S>{S(3), S(10) * d2r, S(0), S(0), S(0)};
  sc.setpoint.knots[3] = SetpointKnot<S>{S(4), S(0), S(0), S(0), S(0)};
  sc.setpoint.knot_count = 4;
  S rms[2] = {S(0), S(0)};
  for (int aid = 0; aid < 2; ++aid) {
    auto cfg = quadftc::sim::default_config<S>(sc, 2u);
    cfg.altitude_loop = true;
    cfg.aided_attitude = aid == 1;
    quadftc::sim::ClosedLoop<S, quadftc::NominalBackstepping<S>> loop(cfg, quadftc::sim::make_nominal<S>(false, true));
    S sum = S(0);
    int n = 0;
    for (long i = 0; i < loop.step_count(); ++i) {
      const quadftc::sim::StepRecord<S> r = loop.step();
      if (r.t_s < S(1)) continue;
      // Tilt between the true and the estimated body z axes [deg].
      const quadftc::Vec3<S> zt = r.attitude * quadftc::Vec3<S>::UnitZ();
      const quadftc::Vec3<S> ze = r.attitude_estimate * quadftc::Vec3<S>::UnitZ();
      const S e = std::atan2(zt.cross(ze).norm(), zt.dot(ze)) / d2r;
      sum += e * e;
      ++n;
    }
    rms[aid] = std::sqrt(sum / S(n));
  }
  EXPECT_GT(rms[0], S(0.3)) << rms[0];
  EXPECT_LT(rms[1], S(0.5) * rms[0]) << rms[1] << " " << rms[0];
  EXPECT_LT(rms[1], S(0.2)) << rms[1];
}

TYPED_TEST(SimClosedLoopTest, AltitudeLossIsLargestDropAfterReference) {
  using S = TypeParam;
  quadftc::sim::AltitudeLossAccumulator<S> acc(S(1));
  acc.add(S(0.5), S(7));   // before t_ref: ignored
  acc.add(S(1.0), S(2));   // reference p_z = 2
  acc.add(S(1.5), S(2.5));
  acc.add(S(2.0), S(1));   // climbed: no loss
  acc.add(S(2.5), S(3.25));
  acc.add(S(3.0), std::numeric_limits<S>::quiet_NaN());
  acc.add(S(3.5), S(2.75));
  EXPECT_EQ(acc.altitude_loss_m(), S(1.25));
  quadftc::sim::AltitudeLossAccumulator<S> none(std::numeric_limits<S>::infinity());
  none.add(S(0), S(0));
  none.add(S(1), S(-2));
  EXPECT_EQ(none.altitude_loss_m(), S(0));
}

TYPED_TEST(SimClosedLoopTest, RmsWindowIsBounded) {
  using S = TypeParam;
  quadftc::sim::MetricsParams<S> p;
  p.rms_delay_s = S(0);
  p.rms_window_s = S(5);
  quadftc::sim::MetricsAccumulator<S> m(S(1), p);
  const S d2r = quadftc::Constants<S>::deg_to_rad();
  // 3 deg tilt inside [1, 6] s, 20 deg afterwards: the windowed rms is 3 deg.
  for (int i = 0; i <= 100; ++i) {
    const S t = S(i) * S(0.1);
    const S tilt = t <= S(6) ? S(3) : S(20);
    m.add(t, quadftc::from_euler_zyx<S>(tilt * d2r, S(0), S(0)), false, true);
  }
  EXPECT_NEAR(m.rms_tilt_deg(), S(3), per_type<S>(1e-3, 1e-9));
  EXPECT_NEAR(m.peak_tilt_deg(), S(20), per_type<S>(1e-3, 1e-9));
}

TYPED_TEST(SimClosedLoopTest, HeavyPlantInAttitudeModeReportsAltitudeLost) {
  using S = TypeParam;
  auto cfg = quadftc::sim::default_config<S>(hover_scenario<S>(S(1)), 3u);
  cfg.imu = quadftc::sim::ideal_imu<S>();
  cfg.mismatch.mass_scale = S(1.3);
  // Attitude mode: U = m_model g / R33, so the plant sinks at g (1 - 1/1.3) = 2.263 m/s^2:
  // 1.13 m after 1 s.
  quadftc::sim::ClosedLoop<S, quadftc::NominalBackstepping<S>> att(cfg, quadftc::sim::make_nominal<S>(false, false));
  att.run_until(S(1));
  const S expected = S(0.5) * cfg.vehicle.gravity_mps2 * (S(1) - S(1) / S(1.3));
  EXPECT_NEAR(att.altitude_loss_m(), expected, S(0.03) * expected);
  // The altitude loop holds it far better.
  cfg.altitude_loop = true;
  quadftc::sim::ClosedLoop<S, quadftc::NominalBackstepping<S>> alt(cfg, quadftc::sim::make_nominal<S>(false, true));
  alt.run_until(S(1));
  EXPECT_LT(alt.altitude_loss_m(), S(0.5) * expected);
}

TYPED_TEST(SimClosedLoopTest, LoopTracksTheSetpointSchedule) {
  using S = TypeParam;
  auto sc = hover_scenario<S>(S(2.5));
  const S d2r = quadftc::Constants<S>::deg_to_rad();
  sc.setpoint.knots[0] = SetpointKnot<S>{S(0.5), S(0), S(0), S(0), S(0)};
  sc.setpoint.knots[1] = SetpointKnot<S>{S(0.5), S(10) * d2r, S(0), S(0), S(0)};
  sc.setpoint.knot_count = 2;
  auto cfg = quadftc::sim::default_config<S>(sc, 3u);
  quadftc::sim::ClosedLoop<S, quadftc::NominalBackstepping<S>> loop(cfg, quadftc::sim::make_nominal<S>(false, false));
  loop.run_until(S(2.5));
  const quadftc::Vec3<S> e = quadftc::to_euler_zyx<S>(loop.plant().state().attitude);
  EXPECT_NEAR(e(0) / d2r, S(10), S(1));
  EXPECT_NEAR(loop.setpoint().attitude.x(), std::sin(S(5) * d2r), per_type<S>(1e-6, 1e-14));
  // The metrics measure the error to the setpoint: the peak is the 10 deg step itself (at
  // most), and at the end the error tilt is inside the 2 deg band.
  EXPECT_LE(loop.metrics().peak_tilt_deg(), S(12));
  EXPECT_TRUE(loop.metrics().recovered());
}

}  // namespace
