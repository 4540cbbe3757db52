// Tests of pid.hpp: the wrench against a hand computation, the integrator clamp and
// conditional integration, offset removal under a constant disturbance torque (against the
// PD offset d / (J kp) computed by hand), closed-loop stabilisation of the healthy vehicle
// through the real allocator and rotor limits, bad input, no heap.

#include "quadftc/pid.hpp"

#include <cmath>
#include <cstdint>
#include <limits>

#include "quadftc/allocation.hpp"
#include "quadftc/mixer.hpp"
#include "quadftc/presets.hpp"
#include "quadftc/sim/rigid_body.hpp"
#include "test_support.hpp"

namespace {

using quadftc::Allocation;
using quadftc::BacksteppingOptions;
using quadftc::Constants;
using quadftc::ControlMode;
using quadftc::LawOutput;
using quadftc::Mat4;
using quadftc::PidAttitude;
using quadftc::PidGains;
using quadftc::Quat;
using quadftc::Setpoint;
using quadftc::Status;
using quadftc::Vec3;
using quadftc::Vec4;
using quadftc::VehicleParams;
using quadftc::VehicleState;
using quadftc::test::per_type;

template <typename S>
class PidTest : public ::testing::Test {
 protected:
  VehicleParams<S> vehicle = quadftc::presets::paper_testbed<S>();
  Mat4<S> M = quadftc::plus_mixer(vehicle);
  PidGains<S> gains = quadftc::presets::tuned_pid<S>();

  static Allocation<S> unsaturated() { return Allocation<S>{Vec4<S>::Zero(), Vec4<S>::Zero(), 0, Status::ok}; }
  quadftc::sim::RigidBody<S> body() const {
    return quadftc::sim::RigidBody<S>(quadftc::sim::RigidBodyParams<S>{
        vehicle.mass_kg, Vec3<S>(vehicle.inertia_kgm2[0], vehicle.inertia_kgm2[1], vehicle.inertia_kgm2[2]),
        vehicle.gravity_mps2});
  }
  static S angle_between(const Quat<S>& a, const Quat<S>& b) {
    const Quat<S> d = a.conjugate() * b;
    return S(2) * std::atan2(d.vec().norm(), std::abs(d.w()));
  }
};
TYPED_TEST_SUITE(PidTest, quadftc::test::Scalars, quadftc::test::ScalarNames);

TYPED_TEST(PidTest, WrenchEqualsHandComputation) {
  using S = TypeParam;
  BacksteppingOptions<S> o;
  o.mode = ControlMode::altitude_attitude;
  PidAttitude<S> pid(this->vehicle, this->gains, this->M, o);
  ASSERT_EQ(pid.status(), Status::ok);
  const Quat<S> q = quadftc::from_euler_zyx<S>(S(0.2), S(-0.1), S(0.3));
  const Vec3<S> w(S(0.5), S(-0.4), S(0.2));
  const Setpoint<S> sp{Quat<S>::Identity(), S(-1)};
  const VehicleState<S> x{q, w, S(-0.8), S(0.1)};
  // Build up a known integral: 10 steps of 1 ms with this error (no clamp reached).
  LawOutput<S> out = pid.compute(x, sp);
  for (int i = 0; i < 10; ++i) ASSERT_EQ(pid.adapt(out, this->unsaturated(), S(1e-3)), Status::ok);
  out = pid.compute(x, sp);

  // By hand: q_d = identity, q has r0 > 0, so e = 2 (r1, r2, r3) and I = 10 ms * e.
  const S e1 = S(2) * q.x(), e2 = S(2) * q.y(), e3 = S(2) * q.z();
  const S i1 = S(0.01) * e1, i2 = S(0.01) * e2, i3 = S(0.01) * e3;
  const S J1 = this->vehicle.inertia_kgm2[0], J2 = this->vehicle.inertia_kgm2[1], J3 = this->vehicle.inertia_kgm2[2];
  const S tol = per_type<S>(2e-6, 1e-12);
  EXPECT_NEAR(out.wrench(1), J1 * (-S(256) * e1 - S(512) * i1 - S(31.5) * S(0.5)), tol);
  EXPECT_NEAR(out.wrench(2), J2 * (-S(256) * e2 - S(512) * i2 - S(31.5) * S(-0.4)), tol);
  EXPECT_NEAR(out.wrench(3), J3 * (-S(13) * e3 - S(6.5) * i3 - S(6) * S(0.2)), tol);
  const S R33 = S(2) * q.w() * q.w() + S(2) * q.z() * q.z() - S(1);
  const S U = this->vehicle.mass_kg * (this->vehicle.gravity_mps2 + S(3) * S(0.2) + S(3) * S(0.1)) / R33;
  EXPECT_NEAR(out.wrench(0), U, per_type<S>(1e-6, 1e-12));
  EXPECT_EQ(pid.effectiveness(), this->M);
  // Attitude mode: U = m g / R33.
  PidAttitude<S> att(this->vehicle, this->gains, this->M);
  EXPECT_NEAR(att.compute(x, sp).wrench(0), this->vehicle.mass_kg * this->vehicle.gravity_mps2 / R33,
              per_type<S>(1e-6, 1e-12));
}

// Rate feed-forward: a body rate equal to the reference's, R_e^T omega_d (R_e of q_e =
// q_d^* q, from Eigen here), leaves no damping torque, and the reference acceleration adds
// J R_e^T omega_d_dot: tau(omega = R_e^T omega_d, moving) = tau(omega = 0, constant q_d) +
// J R_e^T omega_d_dot.
TYPED_TEST(PidTest, RateFeedForwardCancelsDampingOfTheReferenceRate) {
  using S = TypeParam;
  const Quat<S> qd = quadftc::from_euler_zyx<S>(S(0.1), S(0.2), S(-0.3));
  const Quat<S> q = qd * quadftc::from_euler_zyx<S>(S(0.15), S(-0.05), S(0.1));
  const quadftc::Mat3<S> ret = (qd.conjugate() * q).toRotationMatrix().transpose();
  Setpoint<S> moving{qd, S(0)};
  moving.body_rate_rad_s = Vec3<S>(S(0.4), S(-0.7), S(1.1));
  moving.body_accel_rad_s2 = Vec3<S>(S(-2), S(3), S(0.5));
  PidAttitude<S> a(this->vehicle, this->gains, this->M);
  PidAttitude<S> b(this->vehicle, this->gains, this->M);
  const LawOutput<S> ff = a.compute(VehicleState<S>{q, ret * moving.body_rate_rad_s, S(0), S(0)}, moving);
  const LawOutput<S> still = b.compute(VehicleState<S>{q, Vec3<S>::Zero(), S(0), S(0)}, Setpoint<S>{qd, S(0)});
  ASSERT_EQ(ff.status, Status::ok);
  const Vec3<S> J(this->vehicle.inertia_kgm2[0], this->vehicle.inertia_kgm2[1], this->vehicle.inertia_kgm2[2]);
  const Vec3<S> expected = still.wrench.template tail<3>() + J.cwiseProduct(ret * moving.body_accel_rad_s2);
  EXPECT_LE((ff.wrench.template tail<3>() - expected).norm(), per_type<S>(1e-7, 1e-15));
  EXPECT_GT((ret * moving.body_accel_rad_s2).norm(), S(1));  // the check is not trivially zero
}

TYPED_TEST(PidTest, IntegratorIsClampedAndHeldWhileSaturated) {
  using S = TypeParam;
  PidAttitude<S> pid(this->vehicle, this->gains, this->M);
  const VehicleState<S> x{quadftc::from_euler_zyx<S>(S(0.3), S(0), S(-0.3)), Vec3<S>::Zero(), S(0), S(0)};
  const Setpoint<S> sp{Quat<S>::Identity(), S(0)};
  const LawOutput<S> out = pid.compute(x, sp);
  for (int i = 0; i < 5000; ++i) (void)pid.adapt(out, this->unsaturated(), S(1e-3));
  // |ki I| <= limit: 30 rad/s^2 roll, 3 rad/s^2 yaw.
  EXPECT_NEAR(S(512) * std::abs(pid.integral().x()), S(30), per_type<S>(1e-4, 1e-10));
  EXPECT_NEAR(S(6.5) * std::abs(pid.integral().z()), S(3), per_type<S>(1e-5, 1e-10));
  const Vec3<S> held = pid.integral();
  pid.reset();
  EXPECT_EQ(pid.integral(), Vec3<S>::Zero());
  // A saturated rotor holds the integral.
  const Allocation<S> sat{Vec4<S>::Zero(), Vec4<S>::Zero(), std::uint8_t{0b0010}, Status::rotor_saturated};
  EXPECT_EQ(pid.adapt(out, sat, S(1e-3)), Status::adaptation_frozen);
  EXPECT_EQ(pid.integral(), Vec3<S>::Zero());
  EXPECT_EQ(pid.adapt(out, this->unsaturated(), S(-1)), Status::bad_dt);
  EXPECT_EQ(pid.integral(), Vec3<S>::Zero());
  EXPECT_GT(held.norm(), S(0));
}

// Constant pitch disturbance torque d: with ki = 0 the PD settles at e = -d / (J kp) (hand
// formula); with the integrator the offset goes away.
TYPED_TEST(PidTest, IntegratorRemovesConstantTorqueOffset) {
  using S = TypeParam;
  const auto body = this->body();
  const S d = S(-0.0174);  // N m: a 20 % loss on the front rotor at hover, in pitch
  const auto settle = [&](const PidGains<S>& g) {
    PidAttitude<S> pid(this->vehicle, g, this->M);
    quadftc::sim::RigidBodyState<S> x;
    const Setpoint<S> sp{Quat<S>::Identity(), S(0)};
    for (int n = 0; n < 6000; ++n) {
      const LawOutput<S> out = pid.compute(VehicleState<S>{x.attitude, x.body_rate_rad_s, S(0), S(0)}, sp);
      Vec4<S> w = out.wrench;
      w(2) += d;
      x = body.step(x, w, w, S(1e-3));
      (void)pid.adapt(out, this->unsaturated(), S(1e-3));
    }
    return S(2) * x.attitude.y();  // e_pitch = 2 r2
  };
  PidGains<S> pd = this->gains;
  pd.ki = {S(0), S(0), S(0)};
  const S expected = d / (this->vehicle.inertia_kgm2[1] * S(256));
  EXPECT_NEAR(settle(pd), expected, per_type<S>(1e-4, 1e-6) * std::abs(expected) + S(1e-6));
  EXPECT_LT(std::abs(settle(this->gains)), S(1e-4));
}

// Healthy vehicle, rotor limits 0..14,000 rpm, default priority: PID stabilises from
// tilted starts and tracks attitude setpoints.
TYPED_TEST(PidTest, StabilisesHealthyVehicleThroughAllocation) {
  using S = TypeParam;
  const auto body = this->body();
  const quadftc::Allocator<S> alloc(quadftc::allocator_params(this->vehicle));
  const S d2r = Constants<S>::deg_to_rad();
  struct Case {
    Vec3<S> start_deg, goal_deg;
  };
  const Case cases[] = {{Vec3<S>(S(20), S(0), S(0)), Vec3<S>::Zero()},
                        {Vec3<S>(S(-15), S(15), S(40)), Vec3<S>::Zero()},
                        {Vec3<S>::Zero(), Vec3<S>(S(30), S(0), S(0))},
                        {Vec3<S>::Zero(), Vec3<S>(S(0), S(-10), S(60))}};
  for (const Case& c : cases) {
    PidAttitude<S> pid(this->vehicle, this->gains, this->M);
    quadftc::sim::RigidBodyState<S> x;
    x.attitude = quadftc::from_euler_zyx<S>(c.start_deg.x() * d2r, c.start_deg.y() * d2r, c.start_deg.z() * d2r);
    const Setpoint<S> sp{quadftc::from_euler_zyx<S>(c.goal_deg.x() * d2r, c.goal_deg.y() * d2r, c.goal_deg.z() * d2r),
                         S(0)};
    for (int n = 0; n < 8000; ++n) {
      const LawOutput<S> out = pid.compute(VehicleState<S>{x.attitude, x.body_rate_rad_s, S(0), S(0)}, sp);
      const Allocation<S> a = alloc.allocate(pid.effectiveness(), out.wrench);
      const Vec4<S> w = this->M * a.omega_sq;
      x = body.step(x, w, w, S(1e-3));
      (void)pid.adapt(out, a, S(1e-3));
    }
    EXPECT_LT(this->angle_between(x.attitude, sp.attitude), S(0.2) * d2r) << c.start_deg.transpose();
    EXPECT_LT(x.body_rate_rad_s.norm(), S(1e-2));
  }
}

TYPED_TEST(PidTest, BadInputAndParameters) {
  using S = TypeParam;
  PidAttitude<S> pid(this->vehicle, this->gains, this->M);
  const S nan = std::numeric_limits<S>::quiet_NaN();
  LawOutput<S> out = pid.compute(VehicleState<S>{Quat<S>(nan, S(0), S(0), S(0)), Vec3<S>(nan, S(0), S(0)), nan, nan},
                                 Setpoint<S>{Quat<S>::Identity(), S(0)});
  EXPECT_TRUE(quadftc::has(out.status, Status::bad_state));
  EXPECT_TRUE(quadftc::all_finite(out.wrench) && quadftc::all_finite(out.z));
  out = pid.compute(VehicleState<S>{quadftc::from_euler_zyx<S>(S(1.5), S(0), S(0)), Vec3<S>::Zero(), S(0), S(0)},
                    Setpoint<S>{Quat<S>(S(0), S(0), S(0), S(0)), S(0)});
  EXPECT_TRUE(quadftc::has(out.status, Status::bad_setpoint));
  EXPECT_TRUE(quadftc::has(out.status, Status::tilt_limited));
  EXPECT_TRUE(quadftc::all_finite(out.wrench));
  // Bad gains are refused, not replaced (docs/design.md §10): validate() names them, the PID
  // reports bad_params, demands nothing (the valid PID demands a restoring torque for the
  // same tilt) and integrates nothing.
  PidGains<S> g = this->gains;
  g.kp[0] = S(-1);
  g.ki[2] = nan;
  EXPECT_EQ(g.validate(), quadftc::PidGainsField::kp | quadftc::PidGainsField::ki);
  PidAttitude<S> broken(this->vehicle, g, this->M);
  EXPECT_EQ(broken.status(), Status::bad_params);
  const VehicleState<S> tilted{quadftc::from_euler_zyx<S>(S(0.3), S(0), S(0)), Vec3<S>::Zero(), S(0), S(0)};
  const Setpoint<S> level{Quat<S>::Identity(), S(0)};
  EXPECT_LT(pid.compute(tilted, level).wrench(1), S(0));
  const LawOutput<S> refused = broken.compute(tilted, level);
  EXPECT_EQ(refused.wrench, Vec4<S>::Zero());
  EXPECT_EQ(refused.status, Status::bad_params);
  Allocation<S> none{};
  none.omega_sq.setZero();
  none.unallocated.setZero();
  LawOutput<S> err = refused;
  err.z << S(0), S(0.1), S(0.1), S(0.1);
  EXPECT_EQ(broken.adapt(err, none, S(1e-3)), Status::bad_params);
  EXPECT_EQ(broken.integral(), Vec3<S>::Zero());
}

TYPED_TEST(PidTest, NoHeapUse) {
  using S = TypeParam;
  PidAttitude<S> pid(this->vehicle, this->gains, this->M);
  const VehicleState<S> x{quadftc::from_euler_zyx<S>(S(0.1), S(0.2), S(0.3)), Vec3<S>(S(0.1), S(0), S(0)), S(0), S(0)};
  const Setpoint<S> sp{Quat<S>::Identity(), S(0)};
  quadftc::test::NoHeap guard;
  const LawOutput<S> out = pid.compute(x, sp);
  const Status st = pid.adapt(out, this->unsaturated(), S(1e-3));
  EXPECT_EQ(st, Status::ok);
  EXPECT_EQ(guard.allocations(), 0u);
}

}  // namespace
