// Tests of gyro_clip.hpp (and Madgwick::rotate_body) against independent references: the
// closed-form rotation about one axis under a constant angular acceleration, Euler's
// rigid-body equations written out per component, Eigen's AngleAxis, and a Madgwick
// filter run on a clipped gyro with and without the compensator.

#include "quadftc/gyro_clip.hpp"

#include <Eigen/Geometry>
#include <cmath>
#include <limits>

#include "quadftc/madgwick.hpp"
#include "test_support.hpp"

namespace {

using quadftc::GyroClipCompensator;
using quadftc::Quat;
using quadftc::Status;
using quadftc::Vec3;
using quadftc::test::per_type;

template <typename Scalar>
class GyroClip : public ::testing::Test {};
TYPED_TEST_SUITE(GyroClip, quadftc::test::Scalars, quadftc::test::ScalarNames);

TYPED_TEST(GyroClip, ClippedAxesAtNinetyEightPercentOfTheRange) {
  using S = TypeParam;
  const S r = S(34.9);
  const S at = S(0.98) * r;
  EXPECT_EQ(quadftc::clipped_axes<S>(Vec3<S>(S(0), S(0), S(0)), r), 0u);
  EXPECT_EQ(quadftc::clipped_axes<S>(Vec3<S>(at, S(0), S(0)), r), 0x1u);
  EXPECT_EQ(quadftc::clipped_axes<S>(Vec3<S>(S(0), -r, S(0)), r), 0x2u);
  EXPECT_EQ(quadftc::clipped_axes<S>(Vec3<S>(S(0), S(0), S(1e6)), r), 0x4u);
  const S below = at * (S(1) - S(4) * std::numeric_limits<S>::epsilon());
  EXPECT_EQ(quadftc::clipped_axes<S>(Vec3<S>(below, -below, below), r), 0u);
  // Non-finite components are not "clipped" (the filter rejects them); no range: nothing is.
  const S nan = std::numeric_limits<S>::quiet_NaN();
  const S inf = std::numeric_limits<S>::infinity();
  EXPECT_EQ(quadftc::clipped_axes<S>(Vec3<S>(nan, inf, r), r), 0x4u);
  for (const S bad : {S(0), S(-1), nan, inf}) EXPECT_EQ(quadftc::clipped_axes<S>(Vec3<S>::Constant(r), bad), 0u);
}

TYPED_TEST(GyroClip, AngularAccelerationIsEulersEquation) {
  using S = TypeParam;
  const S jx = S(0.011), jy = S(0.013), jz = S(0.021);
  const Vec3<S> inv(S(1) / jx, S(1) / jy, S(1) / jz);
  const Vec3<S> tau(S(0.3), S(-0.2), S(0.05));
  const Vec3<S> w(S(12), S(-7), S(3));
  // J w_dot = tau - w x J w, per component (Euler's equations for principal axes).
  const S ax = (tau.x() - (jz - jy) * w.y() * w.z()) / jx;
  const S ay = (tau.y() - (jx - jz) * w.z() * w.x()) / jy;
  const S az = (tau.z() - (jy - jx) * w.x() * w.y()) / jz;
  const Vec3<S> a = quadftc::angular_acceleration<S>(inv, tau, w);
  const S tol = per_type<S>(1e-4, 1e-12);
  EXPECT_NEAR(a.x(), ax, tol * std::abs(ax));
  EXPECT_NEAR(a.y(), ay, tol * std::abs(ay));
  EXPECT_NEAR(a.z(), az, tol * std::abs(az));
}

// One axis decelerated by a constant alpha from w0 beyond the range: the rate is linear in
// time, w(t) = w0 + alpha t, and the reading is clip(w(t_k)). Rotation missed up to the
// first in-range sample t_n: int_0^t_n w dt - sum_k read_k dt, in closed form.
template <typename S>
struct ConstantDeceleration {
  S w0, alpha, range, dt;
  [[nodiscard]] S rate(int k) const { return w0 + alpha * dt * static_cast<S>(k); }
  [[nodiscard]] S read(int k) const { return quadftc::clamp(rate(k), -range, range); }
  [[nodiscard]] S angle(int k) const {  // exact integral from 0 to t_k
    const S t = dt * static_cast<S>(k);
    return w0 * t + S(0.5) * alpha * t * t;
  }
};

TYPED_TEST(GyroClip, MissedRotationEqualsTheClosedFormForAConstantTorque) {
  using S = TypeParam;
  for (const S sign : {S(1), S(-1)}) {
    const ConstantDeceleration<S> m{sign * S(60), -sign * S(110), S(34.9), S(1e-3)};
    GyroClipCompensator<S> clip(m.range);
    double read_sum = 0.0;
    int k = 0;
    Vec3<S> missed = Vec3<S>::Zero();
    for (; k < 10000; ++k) {
      const Vec3<S> g(m.read(k), S(0), S(0));
      missed = clip.take_missed_rotation(g);
      if (missed.x() != S(0)) break;
      if (k > 0) {
        EXPECT_NE(clip.clipped() & 1u, 0u) << k;
      }
      read_sum += static_cast<double>(m.read(k)) * static_cast<double>(m.dt);
      clip.accumulate(g, Vec3<S>(m.alpha, S(0), S(0)), m.dt);
    }
    // Exit at the first sample below 98 % of the range; the closed form from there.
    ASSERT_LT(std::abs(m.read(k)), S(0.98) * m.range);
    ASSERT_GE(std::abs(m.read(k - 1)), S(0.98) * m.range);
    const double expected = static_cast<double>(m.angle(k)) - read_sum;
    EXPECT_GT(std::abs(expected), 2.5);  // (w0 - R)^2 / (2 |alpha|) = 2.86 rad: the case matters
    EXPECT_NEAR(static_cast<double>(missed.x()), expected, static_cast<double>(per_type<S>(2e-4, 1e-9)) * std::abs(expected)) << sign;
    EXPECT_EQ(missed.y(), S(0));
    EXPECT_EQ(missed.z(), S(0));
    EXPECT_EQ(clip.clipped(), 0u);
    // Re-armed: the next in-range samples return nothing.
    EXPECT_EQ(clip.take_missed_rotation(Vec3<S>(m.read(k + 1), S(0), S(0))), Vec3<S>::Zero());
  }
}

TYPED_TEST(GyroClip, MadgwickWithTheCompensatorFollowsATumbleTheClipHides) {
  using S = TypeParam;
  // Gyro-only filter (beta 0) on a roll tumble: 60 rad/s decelerated at 110 rad/s^2, gyro
  // clipped at 2000 deg/s. Truth: rotation about x by the closed-form angle.
  const ConstantDeceleration<S> m{S(60), S(-110), S(2000) * quadftc::Constants<S>::deg_to_rad(), S(1e-3)};
  quadftc::MadgwickParams<S> p;
  p.beta = S(0);
  quadftc::Madgwick<S> with(p), without(p);
  GyroClipCompensator<S> clip(m.range);
  const Vec3<S> accel(S(0), S(0), S(-9.81));
  const int n = 400;  // 0.4 s: clipped for the first 0.23 s
  for (int k = 0; k < n; ++k) {
    const Vec3<S> g(m.read(k), S(0), S(0));
    ASSERT_EQ(with.rotate_body(clip.take_missed_rotation(g)), Status::ok);
    ASSERT_EQ(with.update_imu(g, accel, m.dt), Status::ok);
    ASSERT_EQ(without.update_imu(g, accel, m.dt), Status::ok);
    clip.accumulate(g, Vec3<S>(m.alpha, S(0), S(0)), m.dt);
  }
  const S angle = m.angle(n);
  const Quat<S> truth(Eigen::AngleAxis<S>(angle, Vec3<S>::UnitX()));
  const double err_with = static_cast<double>(truth.angularDistance(with.attitude()));
  const double err_without = static_cast<double>(truth.angularDistance(without.attitude()));
  // The filter's own errors, present without any clip: its first-order step (q + dt/2 q w,
  // normalised) turns by 2 atan(w dt / 2) instead of w dt, and it holds each in-range sample
  // over the step (rectangle rule) where the truth is linear in time: |alpha| dt^2 / 2 per
  // step. (Over the clipped steps the compensator's sum is the exact integral.)
  double own = 0.0;
  for (int k = 0; k < n; ++k) {
    const double wdt = static_cast<double>(m.rate(k)) * 1e-3;
    own += std::abs(wdt - 2.0 * std::atan(0.5 * wdt));
    if (std::abs(static_cast<double>(m.rate(k))) < 0.98 * static_cast<double>(m.range)) own += 110.0 * 1e-6 / 2.0;
  }
  EXPECT_LT(own, 0.03);
  EXPECT_LT(err_with, own + static_cast<double>(per_type<S>(2e-3, 1e-9)));
  EXPECT_GT(err_without, 2.5);  // the clip alone loses about 3.1 rad
}

TYPED_TEST(GyroClip, BadSamplesAndStuckGyroStayFiniteAndBounded) {
  using S = TypeParam;
  const S r = S(34.9);
  const S nan = std::numeric_limits<S>::quiet_NaN();
  GyroClipCompensator<S> clip(r);
  (void)clip.take_missed_rotation(Vec3<S>(r, S(0), S(0)));
  clip.accumulate(Vec3<S>(r, S(0), S(0)), Vec3<S>(S(-100), S(0), S(0)), S(1e-3));
  // A NaN sample neither ends the clipped interval nor poisons the sum.
  EXPECT_EQ(clip.take_missed_rotation(Vec3<S>(nan, S(0), S(0))), Vec3<S>::Zero());
  EXPECT_EQ(clip.clipped(), 1u);
  clip.accumulate(Vec3<S>(nan, S(0), S(0)), Vec3<S>(nan, S(0), S(0)), S(1e-3));
  for (const S dt : {S(0), S(-1), nan}) clip.accumulate(Vec3<S>(r, S(0), S(0)), Vec3<S>(S(-100), S(0), S(0)), dt);
  const Vec3<S> out = clip.take_missed_rotation(Vec3<S>(S(30), S(0), S(0)));
  EXPECT_TRUE(quadftc::all_finite(out));
  // One good clipped step of 1 ms: -(r + alpha dt / 2) dt + g1 dt.
  const double expected = (-(34.9 - 100.0 * 0.5e-3) + 30.0) * 1e-3;
  EXPECT_NEAR(static_cast<double>(out.x()), expected, per_type<S>(1e-6, 1e-12));
  // A gyro stuck at full scale for 30 s, then released: finite, within the documented cap.
  for (int k = 0; k < 30000; ++k) {
    (void)clip.take_missed_rotation(Vec3<S>(-r, r, S(0)));
    clip.accumulate(Vec3<S>(-r, r, S(0)), Vec3<S>(S(50), S(-70), S(0)), S(1e-3));
  }
  const Vec3<S> big = clip.take_missed_rotation(Vec3<S>::Zero());
  EXPECT_TRUE(quadftc::all_finite(big));
  EXPECT_LE(big.cwiseAbs().maxCoeff(), GyroClipCompensator<S>::kMaxMissedRad);
  EXPECT_EQ(big.cwiseAbs().maxCoeff(), GyroClipCompensator<S>::kMaxMissedRad);  // hit the cap
  // Unknown range: never clipped, never a correction.
  for (const S bad : {S(0), S(-5), nan}) {
    GyroClipCompensator<S> off(bad);
    EXPECT_EQ(off.range_rad_s(), S(0));
    (void)off.take_missed_rotation(Vec3<S>::Constant(S(1e3)));
    off.accumulate(Vec3<S>::Constant(S(1e3)), Vec3<S>::Constant(S(-1e3)), S(1e-3));
    EXPECT_EQ(off.clipped(), 0u);
    EXPECT_EQ(off.take_missed_rotation(Vec3<S>::Zero()), Vec3<S>::Zero());
  }
  // reset() forgets an interval in progress.
  (void)clip.take_missed_rotation(Vec3<S>(r, S(0), S(0)));
  clip.accumulate(Vec3<S>(r, S(0), S(0)), Vec3<S>(S(-100), S(0), S(0)), S(1e-3));
  clip.reset();
  EXPECT_EQ(clip.clipped(), 0u);
  EXPECT_EQ(clip.take_missed_rotation(Vec3<S>::Zero()), Vec3<S>::Zero());
}

TYPED_TEST(GyroClip, RotateBodyComposesWithAngleAxisAndRefusesNonFinite) {
  using S = TypeParam;
  quadftc::Madgwick<S> f;
  const Quat<S> q0(Eigen::AngleAxis<S>(S(0.7), Vec3<S>(S(1), S(2), S(-1)).normalized()));
  ASSERT_EQ(f.reset(q0), Status::ok);
  const Vec3<S> rv(S(2.5), S(-1), S(0.4));  // 2.72 rad: beyond small angles
  ASSERT_EQ(f.rotate_body(rv), Status::ok);
  const Quat<S> expected = q0 * Quat<S>(Eigen::AngleAxis<S>(rv.norm(), rv.normalized()));
  EXPECT_LT(expected.angularDistance(f.attitude()), per_type<S>(2e-6, 1e-14));
  EXPECT_NEAR(f.attitude().norm(), S(1), per_type<S>(1e-6, 1e-14));
  const Quat<S> before = f.attitude();
  EXPECT_EQ(f.rotate_body(Vec3<S>::Zero()), Status::ok);
  EXPECT_EQ(f.attitude().coeffs(), before.coeffs());
  const S nan = std::numeric_limits<S>::quiet_NaN();
  const S inf = std::numeric_limits<S>::infinity();
  for (const Vec3<S>& bad : {Vec3<S>(nan, S(0), S(0)), Vec3<S>(S(0), inf, S(0)), Vec3<S>::Constant(std::numeric_limits<S>::max()).eval()}) {
    EXPECT_EQ(f.rotate_body(bad), Status::bad_state);
    EXPECT_EQ(f.attitude().coeffs(), before.coeffs());
  }
}

TYPED_TEST(GyroClip, NoHeap) {
  using S = TypeParam;
  quadftc::test::NoHeap guard;
  GyroClipCompensator<S> clip(S(34.9));
  quadftc::Madgwick<S> f;
  for (int k = 0; k < 100; ++k) {
    const Vec3<S> g(S(40) - S(0.1) * static_cast<S>(k), S(0), S(0));
    (void)f.rotate_body(clip.take_missed_rotation(g));
    clip.accumulate(g, quadftc::angular_acceleration<S>(Vec3<S>::Constant(S(90)), Vec3<S>(S(-1), S(0), S(0)), g),
                    S(1e-3));
  }
  EXPECT_EQ(guard.allocations(), 0u);
}

}  // namespace
