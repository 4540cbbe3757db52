// Tests of madgwick.hpp against independent references: attitudes and sensor samples
// built in the test from Euler angles and rotations, the closed-form kinematics of
// quaternion.hpp, bounds derived below, and a peer implementation's output on real data
// (../shared/data/madgwick_reference, see its SOURCE.md).

#include "quadftc/madgwick.hpp"

#include <array>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <limits>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "quadftc/quaternion.hpp"
#include "test_support.hpp"

namespace {

using quadftc::Constants;
using quadftc::EarthFrame;
using quadftc::Madgwick;
using quadftc::MadgwickParams;
using quadftc::Mat3;
using quadftc::Quat;
using quadftc::Status;
using quadftc::Vec3;
using quadftc::Vec4;
using quadftc::test::per_type;
using quadftc::test::Tol;

// ---------------------------------------------------------------------------------------
// Reference data: one row per sample, columns as in SOURCE.md (time, gyro, accel, mag, q).
using Row = std::array<double, 14>;

const char* const kReferenceFile = "data/madgwick_reference/example_data_marg_beta0.1_256hz.csv";

// Reads the CSV once; an empty vector means the file is absent or unreadable.
const std::vector<Row>& reference_rows() {
  static const std::vector<Row> rows = [] {
    std::vector<Row> out;
    std::ifstream in(quadftc::test::shared_path(kReferenceFile));
    if (!in) return out;
    std::string line;
    std::getline(in, line);  // header
    while (std::getline(in, line)) {
      if (line.empty()) continue;
      Row r{};
      const char* p = line.c_str();
      for (double& value : r) {
        char* end = nullptr;
        value = std::strtod(p, &end);
        if (end == p) return std::vector<Row>{};  // malformed: treat as absent
        p = (*end == ',') ? end + 1 : end;
      }
      out.push_back(r);
    }
    return out;
  }();
  return rows;
}

template <typename S>
Vec3<S> col3(const Row& r, std::size_t first) {
  return Vec3<S>(static_cast<S>(r[first]), static_cast<S>(r[first + 1]), static_cast<S>(r[first + 2]));
}

// ---------------------------------------------------------------------------------------
// Helpers built from quaternion.hpp / Eigen only.

// Angle [rad] of the rotation between two attitudes, accurate for small angles.
template <typename S>
S angle_between(const Quat<S>& a, const Quat<S>& b) {
  const Quat<S> e = a.conjugate() * b;
  return S(2) * std::atan2(e.vec().norm(), std::abs(e.w()));
}

// Same attitude up to sign, as a 4-vector distance.
template <typename S>
S quat_distance(const Quat<S>& a, const Quat<S>& b) {
  const Vec4<S> va = quadftc::to_wxyz(a), vb = quadftc::to_wxyz(b);
  return std::min((va - vb).norm(), (va + vb).norm());
}

template <typename S>
bool unit_and_finite(const Quat<S>& q, S tol) {
  return quadftc::all_finite(q) && std::abs(q.norm() - S(1)) <= tol;
}

template <typename S>
MadgwickParams<S> make_params(S beta, EarthFrame frame) {
  MadgwickParams<S> p;
  p.beta = beta;
  p.frame = frame;
  return p;
}

// Specific force measured at rest with attitude q: -gravity expressed in the body.
// NED: gravity (0, 0, +g) so the accel reads R^T (0, 0, -g); z-up: R^T (0, 0, +g).
template <typename S>
Vec3<S> accel_at_rest(const Quat<S>& q, EarthFrame frame) {
  const S up_z = frame == EarthFrame::ned ? S(-1) : S(1);
  return quadftc::rotation_matrix(q).transpose() * Vec3<S>(S(0), S(0), up_z * Constants<S>::standard_gravity());
}

// Magnetometer sample for an earth field with horizontal part along +x (north) and the
// given dip below the horizon, scaled to 0.5 (gauss-like); in z-up "below" is -z.
template <typename S>
Vec3<S> mag_at(const Quat<S>& q, EarthFrame frame, S dip_rad) {
  const S down_z = frame == EarthFrame::ned ? S(1) : S(-1);
  const Vec3<S> b(std::cos(dip_rad), S(0), down_z * std::sin(dip_rad));
  return quadftc::rotation_matrix(q).transpose() * (S(0.5) * b);
}

template <typename S>
class MadgwickTest : public ::testing::Test {
 protected:
  std::mt19937 rng{20240611u};
  S uniform(double lo, double hi) {
    std::uniform_real_distribution<double> u(lo, hi);
    return static_cast<S>(u(rng));
  }
  Vec3<S> random_vec(double scale) {
    return Vec3<S>(uniform(-scale, scale), uniform(-scale, scale), uniform(-scale, scale));
  }
  Quat<S> random_quat() {
    std::normal_distribution<double> n(0.0, 1.0);
    Quat<S> q(static_cast<S>(n(rng)), static_cast<S>(n(rng)), static_cast<S>(n(rng)), static_cast<S>(n(rng)));
    q.normalize();
    return q;
  }
};
TYPED_TEST_SUITE(MadgwickTest, quadftc::test::Scalars, );

constexpr std::array<EarthFrame, 2> kFrames{EarthFrame::ned, EarthFrame::z_up};

// ---------------------------------------------------------------------------------------

TYPED_TEST(MadgwickTest, BetaFromGyroError) {
  using S = TypeParam;
  // sqrt(3/4) * 2 / sqrt(3) = 1 by hand.
  EXPECT_NEAR(quadftc::beta_from_gyro_error<S>(S(2) / std::sqrt(S(3))), S(1), S(4) * Tol<S>::tight);
  EXPECT_EQ(quadftc::beta_from_gyro_error<S>(S(0)), S(0));
  static_assert(quadftc::beta_from_gyro_error<S>(S(0)) == S(0), "constexpr");
}

TYPED_TEST(MadgwickTest, LevelAtRestStaysIdentity) {
  using S = TypeParam;
  const S dt = S(1) / S(256);
  for (const EarthFrame frame : kFrames) {
    const Vec3<S> acc = accel_at_rest<S>(Quat<S>::Identity(), frame);
    const Vec3<S> mag = mag_at<S>(Quat<S>::Identity(), frame, S(1.1));
    Madgwick<S> imu(make_params<S>(S(0.1), frame));
    Madgwick<S> marg(make_params<S>(S(0.1), frame));
    for (int i = 0; i < 1000; ++i) {
      ASSERT_EQ(imu.update_imu(Vec3<S>::Zero(), acc, dt), Status::ok);
      ASSERT_EQ(marg.update_marg(Vec3<S>::Zero(), acc, mag, dt), Status::ok);
    }
    // At the optimum the residual is at rounding level, so each step moves by less than
    // beta dt; a wrong gravity sign would flip the filter over instead.
    const S bound = S(1.05) * S(2) * S(0.1) * dt + per_type<S>(1e-5, 1e-12);
    EXPECT_LE(angle_between<S>(imu.attitude(), Quat<S>::Identity()), bound);
    EXPECT_LE(angle_between<S>(marg.attitude(), Quat<S>::Identity()), bound);
    // Initialisation from the same samples is the identity.
    Madgwick<S> init(make_params<S>(S(0.1), frame));
    ASSERT_EQ(init.reset(quadftc::from_euler_zyx<S>(S(1), S(-0.5), S(2))), Status::ok);
    ASSERT_EQ(init.init_from_accel_mag(acc, mag), Status::ok);
    EXPECT_LE(quat_distance<S>(init.attitude(), Quat<S>::Identity()), S(10) * Tol<S>::tight);
  }
}

TYPED_TEST(MadgwickTest, ConvergesToLevelFromTiltedStart) {
  using S = TypeParam;
  const S beta = S(0.1), dt = S(1) / S(256);
  // Near the optimum the gravity error is isotropic in the two tilt directions, so the
  // normalised gradient step (length <= 2 beta dt in angle) points straight at level and
  // the final tilt error is at most one step; 5 % covers the second-order terms.
  const S bound = S(1.05) * S(2) * beta * dt + per_type<S>(1e-5, 1e-12);
  for (const EarthFrame frame : kFrames) {
    Madgwick<S> f(make_params<S>(beta, frame));
    ASSERT_EQ(f.reset(quadftc::from_euler_zyx<S>(S(0.35), S(-0.26), S(0.7))), Status::ok);
    const Vec3<S> acc = accel_at_rest<S>(Quat<S>::Identity(), frame);
    // 0.45 rad tilt at 2 beta = 0.2 rad/s needs about 2.3 s; run 6 s.
    for (int i = 0; i < 6 * 256; ++i) ASSERT_EQ(f.update_imu(Vec3<S>::Zero(), acc, dt), Status::ok);
    EXPECT_LE(quadftc::tilt_angle(f.attitude()), bound);
  }
}

TYPED_TEST(MadgwickTest, ThirtyDegreeRightRollAtRest) {
  using S = TypeParam;
  const S d2r = Constants<S>::deg_to_rad();
  const S beta = S(0.1), dt = S(1) / S(256);
  const Quat<S> truth = quadftc::from_euler_zyx<S>(S(30) * d2r, S(0), S(0));
  const Vec3<S> acc = accel_at_rest<S>(truth, EarthFrame::ned);
  // Hand check of the sample: right wing down, so up (-z_I) has a -y_B (left) part:
  // a = -g (0, sin 30, cos 30).
  const S g = Constants<S>::standard_gravity();
  EXPECT_NEAR(acc.y(), -g * S(0.5), S(10) * g * Tol<S>::tight);
  EXPECT_NEAR(acc.z(), -g * std::sqrt(S(3)) / S(2), S(10) * g * Tol<S>::tight);

  // From level: a pure roll error keeps the trajectory in the (w, x) plane, and the
  // chatter around the optimum is at most one step, 2 beta dt.
  Madgwick<S> f;  // NED default
  for (int i = 0; i < 8 * 256; ++i) ASSERT_EQ(f.update_imu(Vec3<S>::Zero(), acc, dt), Status::ok);
  const Vec3<S> e = quadftc::to_euler_zyx(f.attitude());
  const S bound = S(1.05) * S(2) * beta * dt + per_type<S>(1e-5, 1e-12);
  EXPECT_NEAR(e(0), S(30) * d2r, bound);
  EXPECT_NEAR(e(1), S(0), per_type<S>(1e-5, 1e-12));
  EXPECT_NEAR(e(2), S(0), per_type<S>(1e-5, 1e-12));

  // Initialisation lands on +30 deg directly.
  Madgwick<S> init;
  ASSERT_EQ(init.init_from_accel(acc), Status::ok);
  const Vec3<S> ei = quadftc::to_euler_zyx(init.attitude());
  EXPECT_NEAR(ei(0), S(30) * d2r, S(100) * Tol<S>::tight);
  EXPECT_NEAR(ei(1), S(0), S(100) * Tol<S>::tight);
  EXPECT_NEAR(ei(2), S(0), S(100) * Tol<S>::tight);
}

TYPED_TEST(MadgwickTest, InitFromAccelLevelsAnyAttitude) {
  using S = TypeParam;
  for (const EarthFrame frame : kFrames) {
    Madgwick<S> f(make_params<S>(S(0.1), frame));
    for (int i = 0; i < 200; ++i) {
      const S roll = this->uniform(-3.1, 3.1), pitch = this->uniform(-1.5, 1.5), yaw = this->uniform(-3.1, 3.1);
      const Vec3<S> acc = S(0.7) * accel_at_rest<S>(quadftc::from_euler_zyx(roll, pitch, yaw), frame);
      ASSERT_EQ(f.init_from_accel(acc), Status::ok);
      // Roll and pitch of the sample, yaw zero.
      EXPECT_LE(quat_distance<S>(f.attitude(), quadftc::from_euler_zyx(roll, pitch, S(0))), S(100) * Tol<S>::tight);
      EXPECT_TRUE(unit_and_finite<S>(f.attitude(), S(10) * Tol<S>::tight));
    }
    // Corner cases: inverted, and +-90 deg pitch (roll undefined): the predicted
    // specific force must still match the sample.
    const S half_pi = Constants<S>::pi() / S(2);
    for (const Quat<S>& q : {quadftc::from_euler_zyx<S>(Constants<S>::pi(), S(0), S(0)),
                             quadftc::from_euler_zyx<S>(S(0), half_pi, S(0)),
                             quadftc::from_euler_zyx<S>(S(0), -half_pi, S(0)),
                             quadftc::from_euler_zyx<S>(S(-3.0), S(0.2), S(0))}) {
      const Vec3<S> acc = accel_at_rest<S>(q, frame);
      ASSERT_EQ(f.init_from_accel(acc), Status::ok);
      const Vec3<S> predicted = accel_at_rest<S>(f.attitude(), frame);
      EXPECT_LE((predicted - acc).norm(), S(100) * Constants<S>::standard_gravity() * Tol<S>::tight);
    }
  }
}

TYPED_TEST(MadgwickTest, InitFromAccelMagRecoversAttitude) {
  using S = TypeParam;
  const S dip = S(1.05);  // about 60 deg, mid-latitude
  for (const EarthFrame frame : kFrames) {
    Madgwick<S> f(make_params<S>(S(0.1), frame));
    for (int i = 0; i < 200; ++i) {
      const Quat<S> truth = quadftc::from_euler_zyx<S>(this->uniform(-3.1, 3.1), this->uniform(-1.4, 1.4),
                                                       this->uniform(-3.1, 3.1));
      ASSERT_EQ(f.init_from_accel_mag(accel_at_rest<S>(truth, frame), S(3) * mag_at<S>(truth, frame, dip)),
                Status::ok);
      EXPECT_LE(quat_distance<S>(f.attitude(), truth), S(100) * Tol<S>::tight);
    }
  }
  // NED: heading east (yaw +90 deg) puts north on the left wing (-y_B).
  Madgwick<S> f;
  const Vec3<S> mag_east(S(0), S(-0.2), S(0.4));
  ASSERT_EQ(f.init_from_accel_mag(Vec3<S>(S(0), S(0), S(-9.8)), mag_east), Status::ok);
  EXPECT_NEAR(quadftc::to_euler_zyx(f.attitude())(2), Constants<S>::pi() / S(2), S(100) * Tol<S>::tight);
}

TYPED_TEST(MadgwickTest, MargHeadsToMagneticNorth) {
  using S = TypeParam;
  // A horizontal field makes the error isotropic near the optimum (tilt from gravity,
  // yaw from the field, unit curvature each; the estimated b_z absorbs tilt), so as in
  // the level test the final error is within one step 2 beta dt.
  const S beta = S(0.2), dt = S(1) / S(512);
  const S bound = S(1.05) * S(2) * beta * dt + per_type<S>(1e-5, 1e-12);
  for (const EarthFrame frame : kFrames) {
    const Quat<S> truth = quadftc::from_euler_zyx<S>(S(0.2), S(-0.1), S(1.0));
    const Vec3<S> acc = accel_at_rest<S>(truth, frame), mag = mag_at<S>(truth, frame, S(0));
    Madgwick<S> f(make_params<S>(beta, frame));
    // 1.0 rad of yaw at 2 beta = 0.4 rad/s takes about 2.5 s; run 10 s.
    for (int i = 0; i < 10 * 512; ++i) ASSERT_EQ(f.update_marg(Vec3<S>::Zero(), acc, mag, dt), Status::ok);
    EXPECT_LE(angle_between<S>(f.attitude(), truth), bound);

    // A dipping field makes the error anisotropic: the yaw curvature is about
    // b_x^2 = cos^2(dip) of the tilt curvature, condition number kappa ~ 1 / cos^2(dip).
    // Normalised gradient descent with step eta on a quadratic decreases the error while
    // |x| > kappa eta / 2 and then stays in the sublevel set it reached, which bounds
    // |x| <= eta sqrt(kappa (kappa^2 / 4 + 1)) (10.8 eta for dip 1.2 rad). Shrink beta
    // over the run so that the final step is small, and allow 20 final steps.
    const S dip = S(1.2);
    const Vec3<S> mag_dip = mag_at<S>(truth, frame, dip);
    MadgwickParams<S> p = make_params<S>(beta, frame);
    Madgwick<S> g(p);
    const S beta_min = S(0.002);
    // 10 s at full beta (about 3 s needed), then 10 s decaying to beta_min.
    for (int i = 0; i < 20 * 512; ++i) {
      if (i >= 10 * 512) p.beta = std::max(beta_min, p.beta * S(0.999));
      ASSERT_EQ(g.set_params(p), Status::ok);
      ASSERT_EQ(g.update_marg(Vec3<S>::Zero(), acc, mag_dip, dt), Status::ok);
    }
    EXPECT_LE(angle_between<S>(g.attitude(), truth), S(20) * S(2) * beta_min * dt + per_type<S>(1e-5, 1e-12));
  }
}

TYPED_TEST(MadgwickTest, GyroOnlyMatchesKinematics) {
  using S = TypeParam;
  const S dt = S(1) / S(256);
  // One step with beta = 0 is q + dt q_dot (eq. 9 via quaternion_rate), renormalised.
  {
    Madgwick<S> f(make_params<S>(S(0), EarthFrame::ned));
    const Quat<S> q0 = this->random_quat();
    const Vec3<S> w = this->random_vec(3.0);
    ASSERT_EQ(f.reset(q0), Status::ok);
    ASSERT_EQ(f.update_imu(w, Vec3<S>(S(0.3), S(-0.2), S(-9.7)), dt), Status::ok);
    Vec4<S> expected = quadftc::to_wxyz(q0) + dt * quadftc::quaternion_rate(q0, w);
    expected.normalize();
    EXPECT_LE((quadftc::to_wxyz(f.attitude()) - expected).norm(), S(10) * Tol<S>::tight);
  }
  // Constant rate about a fixed axis: each Euler step plus renormalisation is a rotation
  // by 2 atan(|w| dt / 2) about the same axis (q (x) (1, w dt / 2), normalised), so N steps
  // are the closed-form rotation by N times that angle.
  {
    const Vec3<S> axis = Vec3<S>(S(0.3), S(-1), S(0.6)).normalized();
    const S rate = S(2.5);
    const int steps = 1000;
    Madgwick<S> f(make_params<S>(S(0), EarthFrame::z_up));
    const Quat<S> q0 = this->random_quat();
    ASSERT_EQ(f.reset(q0), Status::ok);
    for (int i = 0; i < steps; ++i) ASSERT_EQ(f.update_imu(rate * axis, Vec3<S>::Zero(), dt), Status::accel_rejected);
    const S per_step = S(2) * std::atan(rate * dt / S(2));
    const Quat<S> expected = q0 * Quat<S>(Eigen::AngleAxis<S>(S(steps) * per_step, axis));
    EXPECT_LE(quat_distance<S>(f.attitude(), expected), per_type<S>(1e-4, 1e-11));
  }
  // Varying rate against the exact integrator: by bi-invariance of the rotation metric the
  // angle error is at most the sum of the per-step deficits |w| dt - 2 atan(|w| dt / 2).
  {
    Madgwick<S> zero_beta(make_params<S>(S(0), EarthFrame::ned));
    Madgwick<S> rejected(make_params<S>(S(0.5), EarthFrame::ned));  // beta unused: accel 0
    const Quat<S> q0 = this->random_quat();
    ASSERT_EQ(zero_beta.reset(q0), Status::ok);
    ASSERT_EQ(rejected.reset(q0), Status::ok);
    Quat<S> exact = q0;
    double deficit = 0.0;
    for (int i = 0; i < 512; ++i) {
      const Vec3<S> w = this->random_vec(4.0);
      ASSERT_EQ(zero_beta.update_imu(w, Vec3<S>(S(1), S(2), S(-9)), dt), Status::ok);
      ASSERT_EQ(rejected.update_imu(w, Vec3<S>::Zero(), dt), Status::accel_rejected);
      exact = quadftc::integrate_body_rate(exact, w, dt);
      const double theta = static_cast<double>(w.norm() * dt);
      deficit += theta - 2.0 * std::atan(theta / 2.0);
    }
    const S rounding = per_type<S>(2e-4, 1e-12);  // 512 steps of a few-ulp rounding
    EXPECT_LE(angle_between<S>(zero_beta.attitude(), exact), static_cast<S>(deficit) + rounding);
    EXPECT_LE(angle_between<S>(rejected.attitude(), exact), static_cast<S>(deficit) + rounding);
    // A rejected accel is exactly the beta = 0 step.
    EXPECT_LE(quat_distance<S>(zero_beta.attitude(), rejected.attitude()), S(0));
    // The bound is not vacuous: it is far below the distance travelled.
    EXPECT_GT(angle_between<S>(q0, exact), S(100) * (static_cast<S>(deficit) + rounding));
  }
}

// The reference run: z-up MARG, identity start, beta 0.1, dt 1/256, all samples.
TYPED_TEST(MadgwickTest, MargReproducesReferenceImplementation) {
  using S = TypeParam;
  const std::vector<Row>& rows = reference_rows();
  if (rows.empty()) {
    GTEST_SKIP() << "reference data absent: " << quadftc::test::shared_path(kReferenceFile);
  }
  ASSERT_EQ(rows.size(), 6959u);
  Madgwick<S> f(make_params<S>(S(0.1), EarthFrame::z_up));
  const S dt = S(1) / S(256);
  double max_err = 0.0, sum_sq = 0.0;
  for (const Row& r : rows) {
    ASSERT_EQ(f.update_marg(col3<S>(r, 1), col3<S>(r, 4), col3<S>(r, 7), dt), Status::ok);
    const Vec4<double> ref(r[10], r[11], r[12], r[13]);
    const double err = (quadftc::to_wxyz(f.attitude()).template cast<double>() - ref).norm();
    max_err = std::max(max_err, err);
    sum_sq += err * err;
  }
  const double rms = std::sqrt(sum_sq / static_cast<double>(rows.size()));
  const char* type = std::is_same<S, float>::value ? "float" : "double";
  std::cout << "[ madgwick reference, z-up, " << type << " ] max |q - q_ref| = " << max_err << ", rms = " << rms
            << " over " << rows.size() << " samples\n";
  this->RecordProperty("max_quaternion_error", std::to_string(max_err));
  this->RecordProperty("rms_quaternion_error", std::to_string(rms));
  EXPECT_LE(max_err, static_cast<double>(per_type<S>(1e-5, 1e-12)));
}

// The same motion in NED/FRD: q_ned = q_x (x) q (x) q_x^*, q_x = (0, 1, 0, 0), i.e.
// (w, x, -y, -z), and every sensor vector (x, -y, -z) (SOURCE.md).
TYPED_TEST(MadgwickTest, NedMargMatchesMappedReference) {
  using S = TypeParam;
  const std::vector<Row>& rows = reference_rows();
  if (rows.empty()) {
    GTEST_SKIP() << "reference data absent: " << quadftc::test::shared_path(kReferenceFile);
  }
  const Vec3<S> flip(S(1), S(-1), S(-1));
  Madgwick<S> f;  // NED default, beta 0.1
  const S dt = S(1) / S(256);
  double max_err = 0.0;
  for (const Row& r : rows) {
    ASSERT_EQ(f.update_marg(col3<S>(r, 1).cwiseProduct(flip), col3<S>(r, 4).cwiseProduct(flip),
                            col3<S>(r, 7).cwiseProduct(flip), dt),
              Status::ok);
    const Vec4<double> ref(r[10], r[11], -r[12], -r[13]);
    max_err = std::max(max_err, (quadftc::to_wxyz(f.attitude()).template cast<double>() - ref).norm());
  }
  const char* type = std::is_same<S, float>::value ? "float" : "double";
  std::cout << "[ madgwick reference, NED/FRD, " << type << " ] max |q - q_ref| = " << max_err << "\n";
  this->RecordProperty("max_quaternion_error_ned", std::to_string(max_err));
  EXPECT_LE(max_err, static_cast<double>(per_type<S>(1e-5, 1e-12)));
}

// ---------------------------------------------------------------------------------------
// Bad data (docs/design.md §8).

template <typename S>
std::vector<Vec3<S>> bad_vectors() {
  const S nan = std::numeric_limits<S>::quiet_NaN(), inf = std::numeric_limits<S>::infinity();
  const S big = std::numeric_limits<S>::max();
  return {Vec3<S>::Zero(),
          Vec3<S>(S(1e-7), S(0), S(-1e-7)),  // norm 1.4e-7: below the 1e-6 floor
          Vec3<S>(nan, S(0), S(-9.8)),
          Vec3<S>(S(0.1), inf, S(-9.8)),
          Vec3<S>(S(0.1), S(0), -inf),
          Vec3<S>(big, S(0), S(0))};  // squared norm overflows
}

TYPED_TEST(MadgwickTest, BadAccelSkipsCorrection) {
  using S = TypeParam;
  const S dt = S(0.004);
  for (const Vec3<S>& bad : bad_vectors<S>()) {
    Madgwick<S> f, twin(make_params<S>(S(0), EarthFrame::ned));
    const Quat<S> q0 = this->random_quat();
    ASSERT_EQ(f.reset(q0), Status::ok);
    ASSERT_EQ(twin.reset(q0), Status::ok);
    const Vec3<S> w = this->random_vec(2.0);
    const Vec3<S> good_mag(S(0.2), S(0.05), S(0.4));
    ASSERT_EQ(twin.update_imu(w, Vec3<S>(S(0), S(0), S(-1)), dt), Status::ok);  // beta 0: gyro only
    EXPECT_EQ(f.update_imu(w, bad, dt), Status::accel_rejected);
    EXPECT_LE(quat_distance<S>(f.attitude(), twin.attitude()), S(0));
    // MARG with a bad accel: both corrections skipped, the mag is not blamed.
    ASSERT_EQ(f.reset(q0), Status::ok);
    EXPECT_EQ(f.update_marg(w, bad, good_mag, dt), Status::accel_rejected);
    EXPECT_LE(quat_distance<S>(f.attitude(), twin.attitude()), S(0));
    EXPECT_TRUE(unit_and_finite<S>(f.attitude(), S(10) * Tol<S>::tight));
    // Both bad: both flagged.
    ASSERT_EQ(f.reset(q0), Status::ok);
    EXPECT_EQ(f.update_marg(w, bad, bad, dt), Status::accel_rejected | Status::mag_rejected);
    EXPECT_TRUE(unit_and_finite<S>(f.attitude(), S(10) * Tol<S>::tight));
  }
}

TYPED_TEST(MadgwickTest, BadMagFallsBackToImu) {
  using S = TypeParam;
  const S dt = S(0.004);
  std::vector<Vec3<S>> bad = bad_vectors<S>();
  // Parallel to gravity: with the estimate level, a vertical field has no heading.
  bad.push_back(Vec3<S>(S(0), S(0), S(0.45)));
  for (const Vec3<S>& mag : bad) {
    Madgwick<S> f, imu;
    const Vec3<S> acc(S(0.4), S(-0.3), S(-9.7));
    const Vec3<S> w = this->random_vec(1.0);
    EXPECT_EQ(f.update_marg(w, acc, mag, dt), Status::mag_rejected);
    EXPECT_EQ(imu.update_imu(w, acc, dt), Status::ok);
    EXPECT_LE(quat_distance<S>(f.attitude(), imu.attitude()), S(0));
    // And the correction did act: the IMU step differs from the gyro-only step.
    Madgwick<S> gyro_only(make_params<S>(S(0), EarthFrame::ned));
    ASSERT_EQ(gyro_only.update_imu(w, acc, dt), Status::ok);
    EXPECT_GT(quat_distance<S>(f.attitude(), gyro_only.attitude()), S(0));
  }
}

TYPED_TEST(MadgwickTest, BadGyroOrDtHoldsState) {
  using S = TypeParam;
  const S nan = std::numeric_limits<S>::quiet_NaN(), inf = std::numeric_limits<S>::infinity();
  const S big = std::numeric_limits<S>::max();
  const Vec3<S> acc(S(0.4), S(-0.3), S(-9.7)), mag(S(0.2), S(0.05), S(0.4));
  Madgwick<S> f;
  const Quat<S> q0 = this->random_quat();
  ASSERT_EQ(f.reset(q0), Status::ok);
  const Vec4<S> held = quadftc::to_wxyz(f.attitude());
  const auto same = [&]() { return quadftc::to_wxyz(f.attitude()) == held; };
  for (const Vec3<S>& g : {Vec3<S>(nan, S(0), S(0)), Vec3<S>(S(0), inf, S(0)), Vec3<S>(S(0), S(0), -inf),
                           Vec3<S>(big, big, S(0))}) {
    EXPECT_EQ(f.update_imu(g, acc, S(0.004)), Status::gyro_rejected);
    EXPECT_TRUE(same());
    EXPECT_EQ(f.update_marg(g, acc, mag, S(0.004)), Status::gyro_rejected);
    EXPECT_TRUE(same());
    EXPECT_EQ(f.update_marg(g, Vec3<S>::Zero(), mag, S(0.004)), Status::gyro_rejected | Status::accel_rejected);
    EXPECT_TRUE(same());
  }
  const S max_dt = f.params().max_dt_s;
  for (const S dt : {S(0), S(-0.004), nan, inf, -inf, S(1.5) * max_dt}) {
    EXPECT_EQ(f.update_imu(Vec3<S>(S(0.1), S(0), S(0)), acc, dt), Status::bad_dt);
    EXPECT_TRUE(same());
    EXPECT_EQ(f.update_marg(Vec3<S>(S(0.1), S(0), S(0)), acc, mag, dt), Status::bad_dt);
    EXPECT_TRUE(same());
  }
  // The stated maximum itself is accepted.
  EXPECT_EQ(f.update_imu(Vec3<S>(S(0.1), S(0), S(0)), acc, max_dt), Status::ok);
  EXPECT_FALSE(same());
}

TYPED_TEST(MadgwickTest, BadInitAndResetInputs) {
  using S = TypeParam;
  const Vec3<S> acc(S(0.4), S(-0.3), S(-9.7));
  for (const Vec3<S>& bad : bad_vectors<S>()) {
    Madgwick<S> f;
    const Quat<S> q0 = this->random_quat();
    ASSERT_EQ(f.reset(q0), Status::ok);
    const Vec4<S> held = quadftc::to_wxyz(f.attitude());
    EXPECT_EQ(f.init_from_accel(bad), Status::accel_rejected);
    EXPECT_TRUE(quadftc::to_wxyz(f.attitude()) == held);
    EXPECT_EQ(f.init_from_accel_mag(bad, Vec3<S>(S(0.2), S(0), S(0.4))), Status::accel_rejected);
    EXPECT_TRUE(quadftc::to_wxyz(f.attitude()) == held);
    // Bad mag: levelled from the accel, yaw zero.
    EXPECT_EQ(f.init_from_accel_mag(acc, bad), Status::mag_rejected);
    Madgwick<S> level;
    ASSERT_EQ(level.init_from_accel(acc), Status::ok);
    EXPECT_LE(quat_distance<S>(f.attitude(), level.attitude()), S(0));
  }
  // Vertical field: no heading.
  Madgwick<S> f;
  EXPECT_EQ(f.init_from_accel_mag(Vec3<S>(S(0), S(0), S(-9.8)), Vec3<S>(S(0), S(0), S(0.5))), Status::mag_rejected);
  EXPECT_LE(quat_distance<S>(f.attitude(), Quat<S>::Identity()), S(10) * Tol<S>::tight);

  const S nan = std::numeric_limits<S>::quiet_NaN();
  EXPECT_EQ(f.reset(Quat<S>(nan, S(0), S(0), S(0))), Status::bad_state);
  EXPECT_TRUE(quadftc::to_wxyz(f.attitude()) == quadftc::to_wxyz(Quat<S>::Identity()));
  EXPECT_EQ(f.reset(Quat<S>(S(0), S(0), S(0), S(0))), Status::bad_state);
  EXPECT_EQ(f.reset(Quat<S>(S(0), S(3), S(0), S(4))), Status::ok);  // normalised
  EXPECT_LE((quadftc::to_wxyz(f.attitude()) - Vec4<S>(S(0), S(0.6), S(0), S(0.8))).norm(), S(4) * Tol<S>::tight);

  MadgwickParams<S> p = f.params();
  p.beta = nan;
  EXPECT_EQ(f.set_params(p), Status::bad_params);
  p.beta = S(-0.1);
  EXPECT_EQ(f.set_params(p), Status::bad_params);
  p.beta = S(0.2);
  p.max_dt_s = S(0);
  EXPECT_EQ(f.set_params(p), Status::bad_params);
  EXPECT_EQ(f.params().beta, S(0.1));
  p.max_dt_s = S(0.02);
  EXPECT_EQ(f.set_params(p), Status::ok);
  EXPECT_EQ(f.params().beta, S(0.2));
}

// Invalid settings at construction are refused, never replaced by the defaults
// (docs/design.md §10): validate() names the field, status() reports bad_params, every update
// and init is refused with the state held, until set_params() installs valid settings.
TYPED_TEST(MadgwickTest, InvalidSettingsAreRefusedUntilReplaced) {
  using S = TypeParam;
  using quadftc::MadgwickField;
  const S nan = std::numeric_limits<S>::quiet_NaN();
  MadgwickParams<S> p;
  p.beta = nan;
  EXPECT_EQ(p.validate(), MadgwickField::beta);
  p.beta = S(0.1);
  p.max_dt_s = S(-1);
  EXPECT_EQ(p.validate(), MadgwickField::max_dt_s);
  p.max_dt_s = S(0.1);
  p.frame = static_cast<EarthFrame>(7);
  EXPECT_EQ(p.validate(), MadgwickField::frame);
  EXPECT_STREQ(quadftc::field_name(p.validate()), "frame");
  Madgwick<S> f(p);
  EXPECT_EQ(f.status(), Status::bad_params);
  const Vec3<S> gyro(S(1), S(0), S(0));
  const Vec3<S> accel(S(0), S(0), S(-9.81));
  const Vec3<S> tilted(S(0), S(-4), S(-9));
  EXPECT_EQ(f.update_imu(gyro, accel, S(1e-3)), Status::bad_params);
  EXPECT_EQ(f.update_marg(gyro, accel, Vec3<S>(S(1), S(0), S(1)), S(1e-3)), Status::bad_params);
  EXPECT_EQ(f.init_from_accel(tilted), Status::bad_params);
  EXPECT_TRUE(quadftc::to_wxyz(f.attitude()) == quadftc::to_wxyz(Quat<S>::Identity()));
  EXPECT_EQ(f.set_params(MadgwickParams<S>{}), Status::ok);
  EXPECT_EQ(f.status(), Status::ok);
  EXPECT_EQ(f.update_imu(gyro, accel, S(1e-3)), Status::ok);
  EXPECT_GT(f.attitude().x(), S(0));  // a positive roll rate turned the estimate
}

// Random mixtures of good and bad samples: the attitude is always finite and unit.
TYPED_TEST(MadgwickTest, AttitudeStaysUnitUnderGarbage) {
  using S = TypeParam;
  const std::vector<Vec3<S>> bad = bad_vectors<S>();
  const S nan = std::numeric_limits<S>::quiet_NaN();
  std::uniform_int_distribution<int> pick(0, 9);
  std::uniform_int_distribution<std::size_t> which(0, bad.size() - 1);
  for (const EarthFrame frame : kFrames) {
    Madgwick<S> f(make_params<S>(S(0.3), frame));
    for (int i = 0; i < 20000; ++i) {
      Vec3<S> g = this->random_vec(20.0), a = this->random_vec(30.0), m = this->random_vec(1.0);
      S dt = this->uniform(0.0, 0.05);
      if (pick(this->rng) == 0) g = bad[which(this->rng)];
      if (pick(this->rng) == 0) a = bad[which(this->rng)];
      if (pick(this->rng) == 0) m = bad[which(this->rng)];
      if (pick(this->rng) == 0) dt = pick(this->rng) < 5 ? nan : S(-dt);
      const Status s = (i % 2 == 0) ? f.update_marg(g, a, m, dt) : f.update_imu(g, a, dt);
      (void)s;
      ASSERT_TRUE(unit_and_finite<S>(f.attitude(), S(10) * Tol<S>::tight)) << "step " << i;
    }
  }
}

TYPED_TEST(MadgwickTest, UpdatesDoNotTouchTheHeap) {
  using S = TypeParam;
  Madgwick<S> f;
  const Vec3<S> acc(S(0.4), S(-0.3), S(-9.7)), mag(S(0.2), S(0.05), S(0.4));
  std::size_t allocations = 0;
  {
    quadftc::test::NoHeap guard;
    Status all = Status::ok;
    all |= f.init_from_accel_mag(acc, mag);
    for (int i = 0; i < 100; ++i) {
      const Vec3<S> w(S(0.01) * S(i), S(-0.2), S(0.3));
      all |= f.update_imu(w, acc, S(0.001));
      all |= f.update_marg(w, acc, mag, S(0.001));
      all |= f.update_marg(w, acc, Vec3<S>::Zero(), S(0.001));
    }
    all |= f.reset(f.attitude());
    allocations = guard.allocations();
    EXPECT_EQ(all, Status::mag_rejected);
  }
  EXPECT_EQ(allocations, 0u);
}

}  // namespace
