// Tests of the rotor gyroscopic terms of sim/rigid_body.hpp and sim/plant.hpp against
// closed-form results: a body carrying a spinning rotor precesses at tau / h under a
// constant transverse torque (mean over the nutation), torque-free motion with rotor
// momentum conserves R (J omega + h_r) and 1/2 omega' J omega, a rotor spin-up yaws the body
// by exactly -Delta h / J_z (momentum exchange), and a spin of several rev/s integrates to
// the closed-form attitude.

#include <cmath>

#include "quadftc/mixer.hpp"
#include "quadftc/presets.hpp"
#include "quadftc/quaternion.hpp"
#include "quadftc/sim/plant.hpp"
#include "quadftc/sim/rigid_body.hpp"
#include "test_support.hpp"

namespace {

using quadftc::Vec3;
using quadftc::Vec4;
using quadftc::sim::RigidBody;
using quadftc::sim::RigidBodyParams;
using quadftc::sim::RigidBodyState;

template <typename Scalar>
class SimGyroscopicTest : public ::testing::Test {
 protected:
  // The RflySim X450's inertia (presets.hpp), written here.
  RigidBodyParams<Scalar> params{Scalar(2.0843), Vec3<Scalar>(Scalar(0.01731), Scalar(0.01977), Scalar(0.03026)),
                                 Scalar(9.8)};
};
TYPED_TEST_SUITE(SimGyroscopicTest, quadftc::test::Scalars, quadftc::test::ScalarNames);

TYPED_TEST(SimGyroscopicTest, PrecessionRateUnderTransverseTorque) {
  using S = TypeParam;
  const RigidBody<S> body(this->params);
  // A strong rotor momentum along z; constant roll torque tau. Linearised (omega small
  // against h / J): J omega_dot = tau - omega x h has the steady solution omega = h x tau / |h|^2
  // = (tau / h) e_y plus a nutation of frequency h / sqrt(Jx Jy) about it.
  const S h = S(2.0), tau = S(0.02);
  const Vec3<S> hr(S(0), S(0), h);
  const Vec4<S> w(S(0), tau, S(0), S(0));
  RigidBodyState<S> x;
  const S nutation = h / std::sqrt(this->params.inertia_kgm2.x() * this->params.inertia_kgm2.y());
  const S period = S(2) * quadftc::Constants<S>::pi() / nutation;
  const int steps_per_period = 200;
  const S dt = period / static_cast<S>(steps_per_period);
  const int periods = 20;
  Vec3<S> mean = Vec3<S>::Zero();
  for (int k = 0; k < periods * steps_per_period; ++k) {
    x = body.step(x, w, w, dt, hr, hr);
    mean += x.body_rate_rad_s;
  }
  mean /= static_cast<S>(periods * steps_per_period);
  const double expected = static_cast<double>(tau / h);  // 0.01 rad/s about +y
  EXPECT_NEAR(static_cast<double>(mean.y()), expected, 0.02 * expected);
  EXPECT_NEAR(static_cast<double>(mean.x()), 0.0, 0.05 * expected);
  // Without the rotor the same torque spins the body up about x instead.
  RigidBodyState<S> y;
  for (int k = 0; k < steps_per_period; ++k) y = body.step(y, w, w, dt);
  EXPECT_NEAR(static_cast<double>(y.body_rate_rad_s.x()), static_cast<double>(tau * period / this->params.inertia_kgm2.x()),
              1e-3 * static_cast<double>(tau * period / this->params.inertia_kgm2.x()));
}

TYPED_TEST(SimGyroscopicTest, TorqueFreeWithRotorMomentumConservesMomentumAndEnergy) {
  using S = TypeParam;
  const RigidBody<S> body(this->params);
  const Vec3<S> hr(S(0), S(0), S(-0.05));
  RigidBodyState<S> x;
  x.attitude = quadftc::from_euler_zyx<S>(S(0.2), S(-0.4), S(0.9));
  x.body_rate_rad_s = Vec3<S>(S(4), S(-3), S(20));  // 3.2 rev/s about z, tilted
  const Vec3<S> l0 = body.angular_momentum_inertial(x, hr);
  const S e0 = body.rotational_energy(x);
  const Vec4<S> zero = Vec4<S>::Zero();
  for (int k = 0; k < 20000; ++k) x = body.step(x, zero, zero, S(2.5e-4), hr, hr);  // 5 s
  const Vec3<S> l1 = body.angular_momentum_inertial(x, hr);
  const double tol = static_cast<double>(quadftc::test::per_type<S>(2e-4, 1e-9));
  EXPECT_LT(static_cast<double>((l1 - l0).norm() / l0.norm()), tol);
  EXPECT_LT(static_cast<double>(std::abs(body.rotational_energy(x) - e0) / e0), tol);
}

TYPED_TEST(SimGyroscopicTest, RotorSpinUpYawsTheBodyByMomentumExchange) {
  using S = TypeParam;
  // Plant with the X450 preset, rotor inertia on; all four rotors commanded from hover
  // speed to hover + d on the CCW pair (motors 1, 2) only: total z momentum of body plus
  // rotors stays zero, so omega_z = -Delta h_z / J_z = 2 J_r d / J_z (h_r = -J_r sum sigma Omega).
  const auto v = quadftc::presets::rflysim_x450<S>();
  auto pp = quadftc::sim::plant_params<S>(v, quadftc::x_mixer(v), 4);
  pp.body.rotor_inertia_kgm2 = quadftc::presets::rflysim_x450_rotor_inertia_kgm2<S>();
  pp.body.gravity_mps2 = S(0);
  pp.motors.time_constant_up_s = pp.motors.time_constant_down_s = S(0.02);
  quadftc::sim::FaultSchedule<S, 4> none{};
  // Zero drag torque so only the exchange acts: a mixer without the kappa row.
  pp.mixer.row(3) = pp.mixer.row(3).cwiseSign() * S(1e-30);
  quadftc::sim::Plant<S, 4> plant(pp, none);
  const S w0 = S(600), d = S(200);
  plant.reset(RigidBodyState<S>{}, Vec4<S>::Constant(w0));
  const Vec4<S> cmd(w0 + d, w0 + d, w0, w0);
  (void)plant.command(cmd.cwiseAbs2());
  for (int k = 0; k < 300; ++k) plant.step(S(1e-3));  // 15 time constants
  const double expected = 2.0 * 1.287e-4 * static_cast<double>(d) / 0.03026;
  EXPECT_NEAR(static_cast<double>(plant.state().body_rate_rad_s.z()), expected, 2e-3 * expected);
  // The pair spins counter-clockwise seen from above, so the body turns clockwise seen from
  // above: +z in FRD.
  EXPECT_GT(static_cast<double>(plant.state().body_rate_rad_s.z()), 0.0);
}

TYPED_TEST(SimGyroscopicTest, SeveralRevolutionsPerSecondIntegrateToTheClosedForm) {
  using S = TypeParam;
  const RigidBody<S> body(this->params);
  RigidBodyState<S> x;
  const S rate = S(25);  // about 4 rev/s about the principal z axis: exact q(t) = exp(rate t / 2 e_z)
  x.body_rate_rad_s = Vec3<S>(S(0), S(0), rate);
  const Vec4<S> zero = Vec4<S>::Zero();
  const S dt = S(2.5e-4);  // 1 kHz control with 4 RK4 substeps
  const int n = 8000;      // 2 s
  for (int k = 0; k < n; ++k) x = body.step(x, zero, zero, dt);
  const S t = dt * static_cast<S>(n);
  const S yaw = rate * t;
  const quadftc::Quat<S> exact(std::cos(yaw / S(2)), S(0), S(0), std::sin(yaw / S(2)));
  const double err = static_cast<double>(exact.angularDistance(x.attitude));
  EXPECT_LT(err, static_cast<double>(quadftc::test::per_type<S>(2e-3, 1e-8)));
}

}  // namespace
