// Tests of backstepping.hpp: the wrench against a hand computation, the Lyapunov
// derivative against -alpha^T C D alpha - z^T K z (numerical derivative along the plant,
// also with a moving reference and its feed-forward),
// monotone V and convergence along RK4 trajectories from a sweep of start/goal pairs, the
// linearised step response of the tuned preset, Remark 6 hysteresis, and bad input.

#include "quadftc/backstepping.hpp"

#include <array>
#include <cmath>
#include <limits>
#include <random>

#include "quadftc/mixer.hpp"
#include "quadftc/presets.hpp"
#include "test_support.hpp"

namespace {

using quadftc::BacksteppingGains;
using quadftc::BacksteppingLaw;
using quadftc::BacksteppingOptions;
using quadftc::Constants;
using quadftc::ControlMode;
using quadftc::HemisphereSwitching;
using quadftc::LawOutput;
using quadftc::Quat;
using quadftc::Setpoint;
using quadftc::Status;
using quadftc::Vec3;
using quadftc::Vec4;
using quadftc::VehicleParams;
using quadftc::VehicleState;
using quadftc::test::per_type;

// Plant of docs/design.md §3 written independently of the library: p_z_dot = v_z,
// v_z_dot = g - R33 U / m, q_dot = 1/2 q (x) (0, omega), J omega_dot = -omega x J omega + tau.
template <typename S>
struct Plant {
  S m;
  S g;
  Vec3<S> J;

  struct Deriv {
    S pz = S(0), vz = S(0);
    Vec4<S> q;  // (r0, r1, r2, r3)
    Vec3<S> w;
  };

  Deriv derivative(const VehicleState<S>& x, const Vec4<S>& wrench) const {
    Deriv d;
    const S r0 = x.attitude.w(), r1 = x.attitude.x(), r2 = x.attitude.y(), r3 = x.attitude.z();
    const S R33 = r0 * r0 - r1 * r1 - r2 * r2 + r3 * r3;  // unit q: = 2 r0^2 + 2 r3^2 - 1
    d.pz = x.velocity_z_mps;
    d.vz = g - R33 * wrench(0) / m;
    const Vec3<S>& w = x.body_rate_rad_s;
    // Hamilton product q (x) (0, w), halved.
    d.q(0) = S(-0.5) * (r1 * w.x() + r2 * w.y() + r3 * w.z());
    d.q(1) = S(0.5) * (r0 * w.x() + r2 * w.z() - r3 * w.y());
    d.q(2) = S(0.5) * (r0 * w.y() + r3 * w.x() - r1 * w.z());
    d.q(3) = S(0.5) * (r0 * w.z() + r1 * w.y() - r2 * w.x());
    const Vec3<S> Jw = J.cwiseProduct(w);
    d.w = (wrench.template tail<3>() - w.cross(Jw)).cwiseQuotient(J);
    return d;
  }

  static VehicleState<S> advance(const VehicleState<S>& x, const Deriv& d, S h) {
    VehicleState<S> y;
    y.position_z_m = x.position_z_m + h * d.pz;
    y.velocity_z_mps = x.velocity_z_mps + h * d.vz;
    const Vec4<S> q(x.attitude.w() + h * d.q(0), x.attitude.x() + h * d.q(1), x.attitude.y() + h * d.q(2),
                    x.attitude.z() + h * d.q(3));
    y.attitude = Quat<S>(q(0), q(1), q(2), q(3));
    y.body_rate_rad_s = x.body_rate_rad_s + h * d.w;
    return y;
  }

  // One RK4 step with the law evaluated at every stage (continuous feedback).
  template <typename Law>
  VehicleState<S> rk4(Law& law, const VehicleState<S>& x, const Setpoint<S>& sp, S h) const {
    const Deriv k1 = derivative(x, law.compute(x, sp).wrench);
    const VehicleState<S> x2 = advance(x, k1, h / S(2));
    const Deriv k2 = derivative(x2, law.compute(x2, sp).wrench);
    const VehicleState<S> x3 = advance(x, k2, h / S(2));
    const Deriv k3 = derivative(x3, law.compute(x3, sp).wrench);
    const VehicleState<S> x4 = advance(x, k3, h);
    const Deriv k4 = derivative(x4, law.compute(x4, sp).wrench);
    Deriv sum;
    sum.pz = (k1.pz + S(2) * k2.pz + S(2) * k3.pz + k4.pz) / S(6);
    sum.vz = (k1.vz + S(2) * k2.vz + S(2) * k3.vz + k4.vz) / S(6);
    sum.q = (k1.q + S(2) * k2.q + S(2) * k3.q + k4.q) / S(6);
    sum.w = (k1.w + S(2) * k2.w + S(2) * k3.w + k4.w) / S(6);
    VehicleState<S> y = advance(x, sum, h);
    y.attitude.normalize();
    return y;
  }
};

template <typename S>
Plant<S> testbed_plant() {
  const VehicleParams<S> v = quadftc::presets::paper_testbed<S>();
  return Plant<S>{v.mass_kg, v.gravity_mps2, Vec3<S>(v.inertia_kgm2[0], v.inertia_kgm2[1], v.inertia_kgm2[2])};
}

template <typename S>
VehicleState<S> state_of(const Quat<S>& q, const Vec3<S>& w, S pz = S(0), S vz = S(0)) {
  return VehicleState<S>{q, w, pz, vz};
}

template <typename S>
Quat<S> euler_deg(double roll, double pitch, double yaw) {
  const S d2r = Constants<S>::deg_to_rad();
  return quadftc::from_euler_zyx<S>(S(roll) * d2r, S(pitch) * d2r, S(yaw) * d2r);
}

// Angle [rad] between two attitudes (q and -q equal); atan2 form, accurate for small angles.
template <typename S>
S attitude_distance(const Quat<S>& a, const Quat<S>& b) {
  const Quat<S> d = a.conjugate() * b;
  return S(2) * std::atan2(d.vec().norm(), std::abs(d.w()));
}

template <typename S>
class BacksteppingTest : public ::testing::Test {
 protected:
  VehicleParams<S> vehicle = quadftc::presets::paper_testbed<S>();
  BacksteppingGains<S> gains = quadftc::presets::tuned_gains<S>();
  std::mt19937 rng{2024u};

  Quat<S> random_quat() {
    std::normal_distribution<double> n(0.0, 1.0);
    Quat<S> q(S(n(rng)), S(n(rng)), S(n(rng)), S(n(rng)));
    q.normalize();
    return q;
  }
  Vec3<S> random_vec(double scale) {
    std::uniform_real_distribution<double> u(-scale, scale);
    return Vec3<S>(S(u(rng)), S(u(rng)), S(u(rng)));
  }
  BacksteppingOptions<S> altitude_options() {
    BacksteppingOptions<S> o;
    o.mode = ControlMode::altitude_attitude;
    return o;
  }
};
TYPED_TEST_SUITE(BacksteppingTest, quadftc::test::Scalars, quadftc::test::ScalarNames);

TYPED_TEST(BacksteppingTest, WrenchEqualsHandComputation) {
  using S = TypeParam;
  // Arbitrary gains so that every term is weighted differently.
  const BacksteppingGains<S> g{S(1.5), S(40), {S(2), S(9), S(7), S(3)}, {S(3), S(11), S(13), S(4)}};
  BacksteppingLaw<S> law(this->vehicle, g, this->altitude_options());
  const Quat<S> q = euler_deg<S>(10, -5, 20);
  const Vec3<S> w(S(0.3), S(-0.2), S(0.1));
  const S pz = S(-1.2), pzd = S(-1.0), vz = S(0.3);
  const LawOutput<S> out = law.compute(state_of<S>(q, w, pz, vz), Setpoint<S>{Quat<S>::Identity(), pzd});
  ASSERT_EQ(out.status, Status::ok);

  // By hand, component by component (q_d = identity so q_e = q, r0 > 0 here).
  const S m = this->vehicle.mass_kg, grav = this->vehicle.gravity_mps2;
  const S J1 = this->vehicle.inertia_kgm2[0], J2 = this->vehicle.inertia_kgm2[1], J3 = this->vehicle.inertia_kgm2[2];
  const S r0 = q.w(), r1 = q.x(), r2 = q.y(), r3 = q.z();
  const S w1 = w.x(), w2 = w.y(), w3 = w.z();
  const S e = pz - pzd;
  // alpha = -(e, r); z = (vz + d1 e, w + d r)
  const S z1 = vz + S(2) * e, z2 = w1 + S(9) * r1, z3 = w2 + S(7) * r2, z4 = w3 + S(3) * r3;
  // r_dot = 1/2 (r0 w + r x w); alpha_dot = -(vz, r_dot)
  const S rd1 = S(0.5) * (r0 * w1 + (r2 * w3 - r3 * w2));
  const S rd2 = S(0.5) * (r0 * w2 + (r3 * w1 - r1 * w3));
  const S rd3 = S(0.5) * (r0 * w3 + (r1 * w2 - r2 * w1));
  // v = -f2 + D alpha_dot + C alpha - K z, f2 = (g, -J^-1 (w x J w))
  const S gyro1 = w2 * J3 * w3 - w3 * J2 * w2;
  const S gyro2 = w3 * J1 * w1 - w1 * J3 * w3;
  const S gyro3 = w1 * J2 * w2 - w2 * J1 * w1;
  const S v1 = -grav + S(2) * (-vz) + S(1.5) * (-e) - S(3) * z1;
  const S v2 = gyro1 / J1 + S(9) * (-rd1) + S(40) * (-r1) - S(11) * z2;
  const S v3 = gyro2 / J2 + S(7) * (-rd2) + S(40) * (-r2) - S(13) * z3;
  const S v4 = gyro3 / J3 + S(3) * (-rd3) + S(40) * (-r3) - S(4) * z4;
  const S R33 = S(2) * r0 * r0 + S(2) * r3 * r3 - S(1);
  const S U = -m * v1 / R33;
  const S tol = per_type<S>(2e-6, 1e-13);
  EXPECT_NEAR(out.wrench(0), U, tol * std::abs(U));
  EXPECT_NEAR(out.wrench(1), J1 * v2, tol);
  EXPECT_NEAR(out.wrench(2), J2 * v3, tol);
  EXPECT_NEAR(out.wrench(3), J3 * v4, tol);
  EXPECT_NEAR(out.z(0), z1, tol);
  EXPECT_NEAR(out.z(1), z2, tol);
  EXPECT_NEAR(out.z(3), z4, tol);
  EXPECT_NEAR(out.g2(0), -R33 / m, tol);
  EXPECT_NEAR(out.g2(3), S(1) / J3, tol / J3);

  // The gyroscopic term is cancelled: the plant's omega_dot = J^-1 (tau - w x J w) equals
  // v without it (the designed closed loop).
  const Plant<S> plant = testbed_plant<S>();
  const auto d = plant.derivative(state_of<S>(q, w, pz, vz), out.wrench);
  EXPECT_NEAR(d.w.x(), v2 - gyro1 / J1, per_type<S>(1e-4, 1e-10));
  EXPECT_NEAR(d.w.y(), v3 - gyro2 / J2, per_type<S>(1e-4, 1e-10));
  EXPECT_NEAR(d.w.z(), v4 - gyro3 / J3, per_type<S>(1e-4, 1e-10));
  // ... and the vertical channel gets f2_1 + v1 = g + v1.
  EXPECT_NEAR(d.vz, grav + v1, per_type<S>(1e-5, 1e-12));
}

TYPED_TEST(BacksteppingTest, AttitudeModeGivesHoverThrustOverR33) {
  using S = TypeParam;
  BacksteppingLaw<S> law(this->vehicle, this->gains);
  const Quat<S> q = euler_deg<S>(25, 15, -40);
  // p_z, v_z are not used in attitude mode, even when they are garbage.
  const S nan = std::numeric_limits<S>::quiet_NaN();
  const LawOutput<S> out =
      law.compute(VehicleState<S>{q, Vec3<S>(S(0.1), S(0.2), S(-0.3)), nan, nan}, Setpoint<S>{q, nan});
  EXPECT_EQ(out.status, Status::ok);
  const S expected = this->vehicle.mass_kg * this->vehicle.gravity_mps2 /
                     (std::cos(S(25) * Constants<S>::deg_to_rad()) * std::cos(S(15) * Constants<S>::deg_to_rad()));
  EXPECT_NEAR(out.wrench(0), expected, per_type<S>(1e-5, 1e-12));
  EXPECT_EQ(out.z(0), S(0));
  EXPECT_EQ(out.stabilising(0), S(0));
  // At the setpoint, only the rate feedback and gyroscopic terms remain.
  EXPECT_NEAR(out.error.w(), S(1), per_type<S>(1e-6, 1e-14));
}

TYPED_TEST(BacksteppingTest, TiltFloorBoundsThrust) {
  using S = TypeParam;
  BacksteppingLaw<S> law(this->vehicle, this->gains);
  const S floor = std::cos(S(75) * Constants<S>::deg_to_rad());
  const S hover = this->vehicle.mass_kg * this->vehicle.gravity_mps2;
  for (const double roll : {80.0, 90.0, 135.0, 180.0}) {
    const LawOutput<S> out =
        law.compute(state_of<S>(euler_deg<S>(roll, 0, 0), Vec3<S>::Zero()), Setpoint<S>{Quat<S>::Identity(), S(0)});
    EXPECT_TRUE(quadftc::has(out.status, Status::tilt_limited)) << roll;
    EXPECT_NEAR(out.wrench(0), hover / floor, per_type<S>(1e-5, 1e-12)) << roll;
    EXPECT_TRUE(quadftc::all_finite(out.wrench));
  }
  const LawOutput<S> ok =
      law.compute(state_of<S>(euler_deg<S>(70, 0, 0), Vec3<S>::Zero()), Setpoint<S>{Quat<S>::Identity(), S(0)});
  EXPECT_FALSE(quadftc::has(ok.status, Status::tilt_limited));
  EXPECT_NEAR(ok.wrench(0), hover / std::cos(S(70) * Constants<S>::deg_to_rad()), per_type<S>(1e-4, 1e-11));
}

// Gains of the Lyapunov-derivative tests (all different, so a swapped index shows) and the
// closed form -alpha^T C D alpha - z^T K z for them, C = diag(c1, c2, c2, c2).
template <typename S>
BacksteppingGains<S> lyapunov_test_gains() {
  return BacksteppingGains<S>{S(1.5), S(40), {S(2), S(9), S(7), S(3)}, {S(3), S(11), S(13), S(4)}};
}
template <typename S>
S closed_form_v_dot(const LawOutput<S>& out) {
  const Vec4<S> c(S(1.5), S(40), S(40), S(40)), dd(S(2), S(9), S(7), S(3)), k(S(3), S(11), S(13), S(4));
  return -(out.stabilising.cwiseProduct(c).cwiseProduct(dd).dot(out.stabilising)) - out.z.cwiseProduct(k).dot(out.z);
}

// V_dot along the plant (central difference of V over the exact vector field) equals
// -alpha^T C D alpha - z^T K z: this pins every sign of eqs. (25)-(26).
TYPED_TEST(BacksteppingTest, LyapunovDerivativeMatchesClosedForm) {
  using S = TypeParam;
  BacksteppingLaw<S> law(this->vehicle, lyapunov_test_gains<S>(), this->altitude_options());
  const Plant<S> plant = testbed_plant<S>();
  const S h = per_type<S>(2e-3, 1e-6);
  int checked = 0;
  for (int i = 0; i < 40; ++i) {
    const Quat<S> qd = i % 2 == 0 ? Quat<S>::Identity() : this->random_quat();
    const Setpoint<S> sp{qd, S(-2)};
    // Start within 120 deg of the setpoint (away from the r0 = 0 switch of `shortest`).
    Quat<S> q = this->random_quat();
    if (attitude_distance(q, qd) > S(2.1)) q = qd * quadftc::quat_exp<S>(this->random_vec(1.0));
    const VehicleState<S> x = state_of<S>(q, this->random_vec(2.0), S(-2) + this->random_vec(1.0).x(),
                                          this->random_vec(1.0).y());
    const LawOutput<S> out = law.compute(x, sp);
    if (quadftc::has(out.status, Status::tilt_limited)) continue;  // U not as designed
    ++checked;
    const auto d = plant.derivative(x, out.wrench);
    const S vp = law.lyapunov(law.compute(Plant<S>::advance(x, d, h), sp));
    const S vm = law.lyapunov(law.compute(Plant<S>::advance(x, d, -h), sp));
    const S v_dot = (vp - vm) / (S(2) * h);
    const S expected = closed_form_v_dot(out);
    EXPECT_LT(expected, S(0));
    EXPECT_NEAR(v_dot, expected, per_type<S>(2e-2, 1e-6) * (S(1) + std::abs(expected))) << i;
  }
  EXPECT_GE(checked, 25);
}

// PX4-style sweep of start/goal pairs: along the RK4 closed loop (unsaturated, fault-free)
// V never increases beyond integration error and (q, omega) -> (q_d, 0).
TYPED_TEST(BacksteppingTest, SweepConvergesWithMonotoneLyapunov) {
  using S = TypeParam;
  BacksteppingLaw<S> law(this->vehicle, this->gains);
  const Plant<S> plant = testbed_plant<S>();
  // Roll, pitch, yaw [deg].
  const std::array<std::array<double, 3>, 6> starts = {
      {{0, 0, 0}, {60, 0, 0}, {0, -60, 0}, {0, 0, 170}, {-120, 30, 45}, {45, -45, -90}}};
  const std::array<std::array<double, 3>, 3> goals = {{{0, 0, 0}, {30, 0, 0}, {-20, 15, 120}}};
  const S dt = S(2e-3);
  for (const auto& a : starts) {
    for (const auto& b : goals) {
      law.reset();
      const Setpoint<S> sp{euler_deg<S>(b[0], b[1], b[2]), S(0)};
      VehicleState<S> x = state_of<S>(euler_deg<S>(a[0], a[1], a[2]), Vec3<S>(S(0.5), S(-0.5), S(0.2)));
      if (attitude_distance(x.attitude, sp.attitude) > S(3.0)) continue;  // r0 ~ 0: the switch line
      const S v0 = law.lyapunov(law.compute(x, sp));
      S v_prev = v0;
      S worst_increase = S(0);
      for (int n = 0; n < 3000; ++n) {
        x = plant.rk4(law, x, sp, dt);
        const S v = law.lyapunov(law.compute(x, sp));
        worst_increase = std::max(worst_increase, v - v_prev);
        v_prev = v;
      }
      EXPECT_LE(worst_increase, per_type<S>(1e-5, 1e-11) * v0) << a[0] << " " << a[1] << " " << a[2] << " -> " << b[0] << " " << b[1] << " " << b[2];
      EXPECT_LT(v_prev, per_type<S>(1e-6, 1e-9) * v0);
      EXPECT_LT(attitude_distance(x.attitude, sp.attitude), S(1e-3));
      EXPECT_LT(x.body_rate_rad_s.norm(), S(1e-3));
    }
  }
}

// A moving reference with a closed form (written here, not taken from the library):
// q_d(t) = exp(n1 a sin t) (x) exp(n2 b t). With A = exp(n1 a sin t), B = exp(n2 b t):
// omega_d = R_B^T n1 a cos t + n2 b and omega_d_dot = R_B^T n1 (-a sin t) - (n2 b) x R_B^T n1 a cos t.
template <typename S>
Setpoint<S> moving_reference(S t) {
  // Tilt stays below 40 deg (n2 is 8 deg off the vertical, a = 0.4 rad), so U never needs the R33 floor.
  const Vec3<S> n1 = Vec3<S>(S(1), S(0.5), S(0)).normalized();
  const Vec3<S> n2 = Vec3<S>(S(0.1), S(-0.1), S(1)).normalized();
  const S a = S(0.4), b = S(0.8);
  const Quat<S> qa = quadftc::quat_exp<S>(n1 * (a * std::sin(t)));
  const Quat<S> qb = quadftc::quat_exp<S>(n2 * (b * t));
  const quadftc::Mat3<S> rbt = qb.toRotationMatrix().transpose();
  Setpoint<S> sp;
  sp.attitude = qa * qb;
  sp.position_z_m = S(-2);
  const Vec3<S> wa = rbt * n1 * (a * std::cos(t));
  sp.body_rate_rad_s = wa + n2 * b;
  sp.body_accel_rad_s2 = rbt * n1 * (-a * std::sin(t)) - (n2 * b).cross(wa);
  return sp;
}

// The closed form itself: omega_d against 2 vec(q_d(t)^* q_d(t + h)) / h-type central
// differences, omega_d_dot against the central difference of omega_d.
TYPED_TEST(BacksteppingTest, MovingReferenceOfTheTestsIsConsistent) {
  using S = TypeParam;
  const S h = per_type<S>(1e-3, 1e-5);
  for (const S t : {S(0), S(0.7), S(2.3)}) {
    const Setpoint<S> sp = moving_reference<S>(t);
    const Quat<S> dq = moving_reference<S>(t - h).attitude.conjugate() * moving_reference<S>(t + h).attitude;
    // vec(dq) = sin(|w| h) w / |w| about the midpoint: ~ h omega_d to O(h^2) after the midpoint shift.
    const Vec3<S> w_num = dq.vec() / h;
    EXPECT_LE((w_num - sp.body_rate_rad_s).norm(), per_type<S>(2e-3, 1e-7)) << t;
    const Vec3<S> a_num = (moving_reference<S>(t + h).body_rate_rad_s - moving_reference<S>(t - h).body_rate_rad_s) /
                          (S(2) * h);
    EXPECT_LE((a_num - sp.body_accel_rad_s2).norm(), per_type<S>(2e-3, 1e-7)) << t;
  }
}

// With a moving reference the Lyapunov derivative keeps its closed form
// -alpha^T C D alpha - z^T K z: V(t + h) and V(t - h) along the plant AND the reference.
TYPED_TEST(BacksteppingTest, LyapunovDerivativeWithMovingReferenceMatchesClosedForm) {
  using S = TypeParam;
  BacksteppingLaw<S> law(this->vehicle, lyapunov_test_gains<S>(), this->altitude_options());
  const Plant<S> plant = testbed_plant<S>();
  const S h = per_type<S>(2e-3, 1e-6);
  int checked = 0;
  int missed = 0;  // samples where the law without feed-forward misses the closed form
  for (int i = 0; i < 40; ++i) {
    const S t = S(0.25) * S(i);
    const Setpoint<S> sp = moving_reference<S>(t);
    const Quat<S> q = sp.attitude * quadftc::quat_exp<S>(this->random_vec(1.0));
    const VehicleState<S> x = state_of<S>(q, this->random_vec(2.0), S(-2) + this->random_vec(1.0).x(),
                                          this->random_vec(1.0).y());
    const LawOutput<S> out = law.compute(x, sp);
    if (quadftc::has(out.status, Status::tilt_limited)) continue;
    ++checked;
    const auto d = plant.derivative(x, out.wrench);
    const S vp = law.lyapunov(law.compute(Plant<S>::advance(x, d, h), moving_reference<S>(t + h)));
    const S vm = law.lyapunov(law.compute(Plant<S>::advance(x, d, -h), moving_reference<S>(t - h)));
    const S v_dot = (vp - vm) / (S(2) * h);
    const S expected = closed_form_v_dot(out);
    EXPECT_NEAR(v_dot, expected, per_type<S>(2e-2, 1e-6) * (S(1) + std::abs(expected))) << i;
    // Without the feed-forward the same derivative misses the closed form.
    Setpoint<S> frozen = sp;
    frozen.body_rate_rad_s.setZero();
    frozen.body_accel_rad_s2.setZero();
    const LawOutput<S> out0 = law.compute(x, frozen);
    const auto d0 = plant.derivative(x, out0.wrench);
    const S v0p = law.lyapunov(law.compute(Plant<S>::advance(x, d0, h), moving_reference<S>(t + h)));
    const S v0m = law.lyapunov(law.compute(Plant<S>::advance(x, d0, -h), moving_reference<S>(t - h)));
    const S expected0 = closed_form_v_dot(out0);
    if (std::abs((v0p - v0m) / (S(2) * h) - expected0) > per_type<S>(2e-2, 1e-6) * (S(1) + std::abs(expected0))) {
      ++missed;  // the check above would fail here
    }
  }
  EXPECT_GE(checked, 25);
  EXPECT_GE(2 * missed, checked);
}

// RK4 closed loop on the moving reference (the law sees the reference at each stage time).
template <typename S, typename Law>
VehicleState<S> rk4_tracking(const Plant<S>& plant, Law& law, const VehicleState<S>& x, S t, S h, bool feed_forward) {
  const auto ref = [&](S tt) {
    Setpoint<S> sp = moving_reference<S>(tt);
    if (!feed_forward) {
      sp.body_rate_rad_s.setZero();
      sp.body_accel_rad_s2.setZero();
    }
    return sp;
  };
  const auto k1 = plant.derivative(x, law.compute(x, ref(t)).wrench);
  const VehicleState<S> x2 = Plant<S>::advance(x, k1, h / S(2));
  const auto k2 = plant.derivative(x2, law.compute(x2, ref(t + h / S(2))).wrench);
  const VehicleState<S> x3 = Plant<S>::advance(x, k2, h / S(2));
  const auto k3 = plant.derivative(x3, law.compute(x3, ref(t + h / S(2))).wrench);
  const VehicleState<S> x4 = Plant<S>::advance(x, k3, h);
  const auto k4 = plant.derivative(x4, law.compute(x4, ref(t + h)).wrench);
  typename Plant<S>::Deriv sum;
  sum.pz = (k1.pz + S(2) * k2.pz + S(2) * k3.pz + k4.pz) / S(6);
  sum.vz = (k1.vz + S(2) * k2.vz + S(2) * k3.vz + k4.vz) / S(6);
  sum.q = (k1.q + S(2) * k2.q + S(2) * k3.q + k4.q) / S(6);
  sum.w = (k1.w + S(2) * k2.w + S(2) * k3.w + k4.w) / S(6);
  VehicleState<S> y = Plant<S>::advance(x, sum, h);
  y.attitude.normalize();
  return y;
}

// Along the tracking closed loop V never increases and the vehicle converges onto the moving
// reference (attitude and body rate = omega_d); with the rates zeroed the same law lags.
TYPED_TEST(BacksteppingTest, TracksAMovingReferenceWithMonotoneLyapunov) {
  using S = TypeParam;
  BacksteppingLaw<S> law(this->vehicle, this->gains, this->altitude_options());
  BacksteppingLaw<S> lagging(this->vehicle, this->gains, this->altitude_options());
  const Plant<S> plant = testbed_plant<S>();
  const S dt = S(1e-3);
  VehicleState<S> x = state_of<S>(euler_deg<S>(20, -10, 30), Vec3<S>(S(0.5), S(-0.5), S(0.2)), S(-1), S(0));
  VehicleState<S> y = x;
  const S v0 = law.lyapunov(law.compute(x, moving_reference<S>(S(0))));
  S v_prev = v0;
  S worst_increase = S(0);
  S lag_worst = S(0);
  for (int n = 0; n < 8000; ++n) {
    const S t = dt * S(n);
    x = rk4_tracking(plant, law, x, t, dt, true);
    y = rk4_tracking(plant, lagging, y, t, dt, false);
    const S v = law.lyapunov(law.compute(x, moving_reference<S>(t + dt)));
    worst_increase = std::max(worst_increase, v - v_prev);
    v_prev = v;
    if (n >= 4000) lag_worst = std::max(lag_worst, attitude_distance(y.attitude, moving_reference<S>(t + dt).attitude));
  }
  const Setpoint<S> end = moving_reference<S>(dt * S(8000));
  EXPECT_LE(worst_increase, per_type<S>(1e-5, 1e-11) * v0);
  EXPECT_LT(v_prev, per_type<S>(1e-6, 1e-9) * v0);
  EXPECT_LT(attitude_distance(x.attitude, end.attitude), S(1e-3));
  EXPECT_LT((x.body_rate_rad_s - end.body_rate_rad_s).norm(), S(1e-3));
  EXPECT_NEAR(x.position_z_m, S(-2), S(1e-3));
  // Regulation to the same moving q_d lags by about omega_d / d (|omega_d| ~ 1 rad/s, d = 2 on yaw).
  EXPECT_GT(lag_worst, S(0.02));
}

// The altitude channel converges too (full mode), from 1 m below the setpoint and moving.
TYPED_TEST(BacksteppingTest, AltitudeAndAttitudeConverge) {
  using S = TypeParam;
  BacksteppingLaw<S> law(this->vehicle, this->gains, this->altitude_options());
  const Plant<S> plant = testbed_plant<S>();
  const Setpoint<S> sp{euler_deg<S>(0, 0, 30), S(-2)};
  VehicleState<S> x = state_of<S>(euler_deg<S>(10, -10, 0), Vec3<S>::Zero(), S(-1), S(0.5));
  const S v0 = law.lyapunov(law.compute(x, sp));
  S v_prev = v0;
  for (int n = 0; n < 6000; ++n) {
    x = plant.rk4(law, x, sp, S(2e-3));
    const S v = law.lyapunov(law.compute(x, sp));
    ASSERT_LE(v - v_prev, per_type<S>(1e-5, 1e-11) * v0) << n;
    v_prev = v;
  }
  EXPECT_NEAR(x.position_z_m, S(-2), S(1e-3));
  EXPECT_NEAR(x.velocity_z_mps, S(0), S(1e-3));
  EXPECT_LT(attitude_distance(x.attitude, sp.attitude), S(1e-3));
}

// 30 deg roll setpoint from level: converges, and the small-angle response of the tuned
// preset follows the second-order model of docs/theory.md.
TYPED_TEST(BacksteppingTest, ThirtyDegreeRollSetpointConverges) {
  using S = TypeParam;
  BacksteppingLaw<S> law(this->vehicle, this->gains);
  const Plant<S> plant = testbed_plant<S>();
  const Setpoint<S> sp{euler_deg<S>(30, 0, 0), S(0)};
  VehicleState<S> x = state_of<S>(Quat<S>::Identity(), Vec3<S>::Zero());
  S peak_torque = S(0);
  for (int n = 0; n < 2000; ++n) {
    peak_torque = std::max(peak_torque, std::abs(law.compute(x, sp).wrench(1)));
    x = plant.rk4(law, x, sp, S(1e-3));
  }
  const Vec3<S> e = quadftc::to_euler_zyx(x.attitude);
  EXPECT_NEAR(e.x(), S(30) * Constants<S>::deg_to_rad(), S(1e-4));
  EXPECT_NEAR(e.y(), S(0), S(1e-5));
  EXPECT_NEAR(e.z(), S(0), S(1e-5));
  // Peak roll torque at t = 0 is J1 (c2 + k d) r(0) with r(0) = sin(15 deg): the demand of a
  // pure-stiffness start, computed here from the preset's numbers.
  const S expected_peak = this->vehicle.inertia_kgm2[0] * (S(16) + S(16) * S(31)) * std::sin(S(15) * Constants<S>::deg_to_rad());
  EXPECT_NEAR(peak_torque, expected_peak, per_type<S>(1e-5, 1e-10));
}

TYPED_TEST(BacksteppingTest, SmallAngleStepMatchesLinearModel) {
  using S = TypeParam;
  BacksteppingLaw<S> law(this->vehicle, this->gains);
  const Plant<S> plant = testbed_plant<S>();
  const S phi0 = S(1) * Constants<S>::deg_to_rad();
  // Linear model phi_ddot + (k + d/2) phi_dot + (c2 + k d)/2 phi = 0 from phi(0) = phi0,
  // phi_dot(0) = 0; the tuned roll gains give an underdamped pair (zeta < 1).
  const double c2 = 16, dd = 31, k = 16;
  const double wn = std::sqrt((c2 + k * dd) / 2), zeta = (k + dd / 2) / (2 * wn);
  ASSERT_LT(zeta, 1.0);
  const double wd = wn * std::sqrt(1 - zeta * zeta);
  VehicleState<S> x = state_of<S>(euler_deg<S>(1, 0, 0), Vec3<S>::Zero());
  const Setpoint<S> sp{Quat<S>::Identity(), S(0)};
  double worst = 0;
  for (int n = 1; n <= 500; ++n) {
    x = plant.rk4(law, x, sp, S(1e-3));
    const double t = 1e-3 * n;
    const double phi_lin = static_cast<double>(phi0) * std::exp(-zeta * wn * t) *
                           (std::cos(wd * t) + zeta * wn / wd * std::sin(wd * t));
    const double phi = static_cast<double>(quadftc::to_euler_zyx(x.attitude).x());
    worst = std::max(worst, std::abs(phi - phi_lin));
  }
  // Nonlinearity at 1 deg (sin, cos of half angles) is O(phi0^3).
  EXPECT_LT(worst, 1e-3 * static_cast<double>(phi0));
}

// Remark 6: a 179 deg start goes the short way with hysteresis, from either quaternion of
// the attitude. The paper's law without switching unwinds from the r0 < 0 one.
TYPED_TEST(BacksteppingTest, HysteresisRecoversFrom179DegreesTheShortWay) {
  using S = TypeParam;
  const Plant<S> plant = testbed_plant<S>();
  const Setpoint<S> sp{Quat<S>::Identity(), S(0)};
  const auto travelled = [&](HemisphereSwitching mode, const Quat<S>& q0, Quat<S>* final_q) {
    BacksteppingOptions<S> o;
    o.switching = mode;
    BacksteppingLaw<S> law(this->vehicle, this->gains, o);
    VehicleState<S> x = state_of<S>(q0, Vec3<S>::Zero());
    S angle = S(0);
    for (int n = 0; n < 2000; ++n) {
      const VehicleState<S> y = plant.rk4(law, x, sp, S(2e-3));
      angle += attitude_distance(x.attitude, y.attitude);
      x = y;
    }
    *final_q = x.attitude;
    return angle * Constants<S>::rad_to_deg();
  };
  const Quat<S> q179 = euler_deg<S>(179, 0, 0);
  const Quat<S> q179_neg(-q179.w(), -q179.x(), -q179.y(), -q179.z());
  ASSERT_GT(q179.w(), S(0));
  for (const Quat<S>& q0 : {q179, q179_neg}) {
    Quat<S> qf;
    const S deg = travelled(HemisphereSwitching::hysteresis, q0, &qf);
    EXPECT_LT(deg, S(180));
    EXPECT_GT(deg, S(178.9));
    EXPECT_LT(attitude_distance(qf, sp.attitude), S(1e-3));
  }
  Quat<S> qf;
  EXPECT_GT(travelled(HemisphereSwitching::none, q179_neg, &qf), S(180.5));
  // Near -identity (5 deg away, written with r0 < 0): no switching turns 355 deg.
  const Quat<S> q5 = euler_deg<S>(5, 0, 0);
  const Quat<S> q5_neg(-q5.w(), -q5.x(), -q5.y(), -q5.z());
  EXPECT_GT(travelled(HemisphereSwitching::none, q5_neg, &qf), S(350));
  EXPECT_LT(travelled(HemisphereSwitching::hysteresis, q5_neg, &qf), S(5.1));
  EXPECT_LT(travelled(HemisphereSwitching::shortest, q5_neg, &qf), S(5.1));
}

// Noise across r0 = 0 (roll +-179.5 deg alternately): `shortest` flips the torque each
// sample, hysteresis keeps one direction.
TYPED_TEST(BacksteppingTest, HysteresisDoesNotChatter) {
  using S = TypeParam;
  BacksteppingOptions<S> o;
  BacksteppingLaw<S> shortest(this->vehicle, this->gains, o);
  o.switching = HemisphereSwitching::hysteresis;
  BacksteppingLaw<S> hyst(this->vehicle, this->gains, o);
  const Setpoint<S> sp{Quat<S>::Identity(), S(0)};
  int flips_shortest = 0, flips_hyst = 0;
  S last_s = S(0), last_h = S(0);
  Quat<S> q = euler_deg<S>(179.5, 0, 0);
  for (int n = 0; n < 20; ++n) {
    // Continuous quaternion path through 180 deg: the raw r0 changes sign every sample.
    const Quat<S> step = euler_deg<S>(n % 2 == 0 ? 1.0 : -1.0, 0, 0);
    const S ts = shortest.compute(state_of<S>(q, Vec3<S>::Zero()), sp).wrench(1);
    const S th = hyst.compute(state_of<S>(q, Vec3<S>::Zero()), sp).wrench(1);
    if (n > 0 && ts * last_s < S(0)) ++flips_shortest;
    if (n > 0 && th * last_h < S(0)) ++flips_hyst;
    last_s = ts;
    last_h = th;
    q = q * step;
  }
  EXPECT_GE(flips_shortest, 18);
  EXPECT_EQ(flips_hyst, 0);
  EXPECT_EQ(hyst.hemisphere(), S(1));
  // A real excursion beyond the margin does switch: 200 deg from the start hemisphere.
  (void)hyst.compute(state_of<S>(euler_deg<S>(179.5, 0, 0) * euler_deg<S>(40, 0, 0), Vec3<S>::Zero()), sp);
  EXPECT_EQ(hyst.hemisphere(), S(-1));
  hyst.reset();
  EXPECT_EQ(hyst.hemisphere(), S(0));
}

TYPED_TEST(BacksteppingTest, BadInputGivesFiniteOutputAndFlags) {
  using S = TypeParam;
  BacksteppingLaw<S> law(this->vehicle, this->gains, this->altitude_options());
  const S nan = std::numeric_limits<S>::quiet_NaN();
  const S inf = std::numeric_limits<S>::infinity();
  const Quat<S> q = euler_deg<S>(10, 5, 0);
  const Setpoint<S> sp{Quat<S>::Identity(), S(-1)};
  const S hover = this->vehicle.mass_kg * this->vehicle.gravity_mps2;

  // Non-finite attitude: replaced by q_d, so no attitude torque beyond rate feedback.
  LawOutput<S> out = law.compute(VehicleState<S>{Quat<S>(nan, S(0), S(0), S(0)), Vec3<S>::Zero(), S(-1), S(0)}, sp);
  EXPECT_TRUE(quadftc::has(out.status, Status::bad_state));
  EXPECT_TRUE(quadftc::all_finite(out.wrench));
  EXPECT_NEAR(out.wrench(0), hover, per_type<S>(1e-5, 1e-12));
  EXPECT_LE(out.wrench.template tail<3>().norm(), S(1e-7));
  // Zero quaternion: same fallback.
  out = law.compute(VehicleState<S>{Quat<S>(S(0), S(0), S(0), S(0)), Vec3<S>::Zero(), S(-1), S(0)}, sp);
  EXPECT_TRUE(quadftc::has(out.status, Status::bad_state));
  EXPECT_TRUE(quadftc::all_finite(out.wrench));
  // Non-unit attitude: normalised (same wrench as the unit one) and flagged.
  const LawOutput<S> unit = law.compute(state_of<S>(q, Vec3<S>(S(0.1), S(0), S(0)), S(-1), S(0)), sp);
  EXPECT_EQ(unit.status, Status::ok);
  out = law.compute(state_of<S>(Quat<S>(S(2) * q.coeffs()), Vec3<S>(S(0.1), S(0), S(0)), S(-1), S(0)), sp);
  EXPECT_TRUE(quadftc::has(out.status, Status::bad_state));
  EXPECT_LE((out.wrench - unit.wrench).norm(), per_type<S>(1e-5, 1e-12));
  // Non-finite rate, altitude, velocity.
  out = law.compute(state_of<S>(q, Vec3<S>(nan, S(0), inf), S(-1), S(0)), sp);
  EXPECT_TRUE(quadftc::has(out.status, Status::bad_state));
  EXPECT_TRUE(quadftc::all_finite(out.wrench) && quadftc::all_finite(out.z));
  out = law.compute(state_of<S>(q, Vec3<S>::Zero(), nan, inf), sp);
  EXPECT_TRUE(quadftc::has(out.status, Status::bad_state));
  EXPECT_EQ(out.z(0), S(0));
  // Absurd but finite rate: still finite.
  out = law.compute(state_of<S>(q, Vec3<S>(S(1e30), S(-1e30), S(1e30)), S(-1), S(0)), sp);
  EXPECT_TRUE(quadftc::all_finite(out.wrench) && quadftc::all_finite(out.z));
  // Bad setpoint: identity attitude, altitude held.
  out = law.compute(state_of<S>(q, Vec3<S>::Zero(), S(-3), S(0)), Setpoint<S>{Quat<S>(nan, nan, S(0), S(0)), nan});
  EXPECT_TRUE(quadftc::has(out.status, Status::bad_setpoint));
  EXPECT_FALSE(quadftc::has(out.status, Status::bad_state));
  EXPECT_EQ(out.z(0), S(0));
  EXPECT_NEAR(out.error.w(), q.w(), per_type<S>(1e-6, 1e-14));
  // Non-finite reference rate or acceleration: flagged and used as zero (regulation).
  const LawOutput<S> regulated = law.compute(state_of<S>(q, Vec3<S>(S(0.1), S(0), S(0)), S(-1), S(0)), sp);
  for (int bad = 0; bad < 2; ++bad) {
    Setpoint<S> moving = sp;
    (bad == 0 ? moving.body_rate_rad_s : moving.body_accel_rad_s2) = Vec3<S>(S(0.3), nan, S(0));
    out = law.compute(state_of<S>(q, Vec3<S>(S(0.1), S(0), S(0)), S(-1), S(0)), moving);
    EXPECT_TRUE(quadftc::has(out.status, Status::bad_setpoint)) << bad;
    EXPECT_LE((out.wrench - regulated.wrench).norm(), per_type<S>(1e-6, 1e-13)) << bad;
  }
}

// Invalid configuration is refused, never replaced (docs/design.md §10): the law reports
// bad_params and commands nothing (zero wrench), where the valid law commands hover thrust
// and a restoring torque for the same state.
TYPED_TEST(BacksteppingTest, BadParametersAreRefusedAndReported) {
  using S = TypeParam;
  VehicleParams<S> v = this->vehicle;
  BacksteppingGains<S> g = this->gains;
  const VehicleState<S> x = state_of<S>(euler_deg<S>(20, 0, 0), Vec3<S>::Zero());
  const Setpoint<S> level{Quat<S>::Identity(), S(0)};
  BacksteppingLaw<S> good(v, g);
  EXPECT_EQ(good.status(), Status::ok);
  const LawOutput<S> flying = good.compute(x, level);
  EXPECT_GT(flying.wrench(0), S(0));
  EXPECT_LT(flying.wrench(1), S(0));  // 20 deg right roll: negative roll torque
  v.mass_kg = S(-1);
  v.inertia_kgm2[1] = std::numeric_limits<S>::quiet_NaN();
  g.c2 = S(0);
  g.k[3] = std::numeric_limits<S>::infinity();
  BacksteppingOptions<S> o;
  o.min_r33 = S(2);
  o.hysteresis_margin = S(-1);
  EXPECT_EQ(v.validate(), quadftc::VehicleField::mass_kg | quadftc::VehicleField::inertia_kgm2);
  EXPECT_EQ(g.validate(), quadftc::BacksteppingGainsField::c2 | quadftc::BacksteppingGainsField::k);
  EXPECT_EQ(o.validate(),
            quadftc::BacksteppingOptionsField::min_r33 | quadftc::BacksteppingOptionsField::hysteresis_margin);
  BacksteppingLaw<S> law(v, g, o);
  EXPECT_EQ(law.status(), Status::bad_params);
  // Nothing of the preset or of the given values is flown: the law holds zeros.
  EXPECT_EQ(law.mass_kg(), S(0));
  EXPECT_EQ(law.c2(), S(0));
  const LawOutput<S> out = law.compute(x, level);
  EXPECT_EQ(out.status, Status::bad_params);
  EXPECT_EQ(out.wrench, Vec4<S>::Zero());
  EXPECT_EQ(out.z, Vec4<S>::Zero());
  EXPECT_EQ(out.g2, Vec4<S>::Zero());
  EXPECT_TRUE(quadftc::all_finite(out.stabilising));
  EXPECT_EQ(law.lyapunov(out), S(0));
}

// Positive but unphysical values (a subnormal inertia, a mass near the scalar's range) would
// make 1/J or m g overflow: they are outside the physical range, named by validate() and
// refused (fuzz finding).
TYPED_TEST(BacksteppingTest, UnphysicalParametersAreRefused) {
  using S = TypeParam;
  VehicleParams<S> v = this->vehicle;
  v.inertia_kgm2[2] = std::numeric_limits<S>::denorm_min();
  v.mass_kg = std::numeric_limits<S>::max() / S(4);
  EXPECT_EQ(v.validate(), quadftc::VehicleField::mass_kg | quadftc::VehicleField::inertia_kgm2);
  BacksteppingOptions<S> o;
  o.mode = ControlMode::altitude_attitude;
  BacksteppingLaw<S> law(v, this->gains, o);
  EXPECT_EQ(law.status(), Status::bad_params);
  const LawOutput<S> out = law.compute(state_of<S>(euler_deg<S>(70, 10, 0), Vec3<S>(S(3), S(-2), S(1))),
                                       Setpoint<S>{Quat<S>::Identity(), S(-1)});
  EXPECT_EQ(out.wrench, Vec4<S>::Zero());
  EXPECT_TRUE(quadftc::all_finite(out.g2) && quadftc::all_finite(out.z));
}

TYPED_TEST(BacksteppingTest, NominalControllerAllocatesWithHealthyMixer) {
  using S = TypeParam;
  const quadftc::Mat4<S> M = quadftc::plus_mixer(this->vehicle);
  quadftc::NominalBackstepping<S> ctrl(this->vehicle, this->gains, M);
  BacksteppingLaw<S> law(this->vehicle, this->gains);
  EXPECT_EQ(ctrl.status(), Status::ok);
  EXPECT_EQ(ctrl.effectiveness(), M);
  const VehicleState<S> x = state_of<S>(euler_deg<S>(5, -3, 2), Vec3<S>(S(0.1), S(0.2), S(0.3)));
  const Setpoint<S> sp{Quat<S>::Identity(), S(0)};
  const LawOutput<S> a = ctrl.compute(x, sp);
  EXPECT_EQ(a.wrench, law.compute(x, sp).wrench);
  const int dummy_allocation = 0;
  EXPECT_EQ(ctrl.adapt(a, dummy_allocation, S(1e-3)), Status::ok);
  static_assert(quadftc::is_controller_v<quadftc::NominalBackstepping<S>, S>, "nominal models the Controller concept");
  static_assert(!quadftc::has_estimates_v<quadftc::NominalBackstepping<S>, S>, "nominal carries no estimates");
  EXPECT_EQ(quadftc::estimates_of<S>(ctrl).theta_rho_hat, Vec4<S>::Zero());
  EXPECT_EQ(ctrl.lyapunov(a), law.lyapunov(a));
}

TYPED_TEST(BacksteppingTest, NoHeapUse) {
  using S = TypeParam;
  BacksteppingOptions<S> o = this->altitude_options();
  o.switching = HemisphereSwitching::hysteresis;
  BacksteppingLaw<S> law(this->vehicle, this->gains, o);
  const VehicleState<S> x = state_of<S>(this->random_quat(), this->random_vec(1.0), S(-1), S(0.2));
  const Setpoint<S> sp{this->random_quat(), S(-2)};
  quadftc::test::NoHeap guard;
  const LawOutput<S> out = law.compute(x, sp);
  const S v = law.lyapunov(out);
  EXPECT_TRUE(quadftc::all_finite(out.wrench) && std::isfinite(v));
  EXPECT_EQ(guard.allocations(), 0u);
}

}  // namespace
