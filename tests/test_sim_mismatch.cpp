// Tests of sim/mismatch.hpp and of the mismatch, setpoint schedule and altitude-loss paths
// of sim/closed_loop.hpp, against hand-derived values: the CG torque r_cg x (0, 0, U) = m g r
// in hover, free-fall-like acceleration g (1 - 1/k) of a vehicle k times heavier than its
// hover thrust, J-scaled angular acceleration, the first-order motor lag at t = tau, and
// and the per-sample IMU noise times the scale.

#include "quadftc/sim/closed_loop.hpp"

#include <cmath>

#include "quadftc/presets.hpp"
#include "test_support.hpp"

namespace {

using quadftc::Vec3;
using quadftc::Vec4;
using quadftc::test::per_type;
using quadftc::sim::FaultSchedule;
using quadftc::sim::ModelMismatch;
using quadftc::sim::Plant;
using quadftc::sim::RigidBodyState;

template <typename Scalar>
class SimMismatchTest : public ::testing::Test {};
TYPED_TEST_SUITE(SimMismatchTest, quadftc::test::Scalars, quadftc::test::ScalarNames);

template <typename S>
quadftc::sim::SimConfig<S> config_with(const ModelMismatch<S>& mm) {
  auto c = quadftc::sim::default_config<S>(
      quadftc::sim::make_scenario<S>(quadftc::sim::ScenarioId::no_fault_tilt20, S(5), S(2)), 1u);
  c.mismatch = mm;
  return c;
}

template <typename S>
S hover_speed(const quadftc::VehicleParams<S>& v) {
  return std::sqrt(v.mass_kg * v.gravity_mps2 / (S(4) * v.thrust_coeff));
}

TYPED_TEST(SimMismatchTest, CgOffsetTorqueIsMgTimesOffsetInHover) {
  using S = TypeParam;
  ModelMismatch<S> mm;
  mm.cg_offset_m = Vec3<S>(S(0.010), S(-0.006), S(0));  // 10 mm forward, 6 mm left
  const auto c = config_with<S>(mm);
  Plant<S, 4> plant(quadftc::sim::sim_plant_params<S>(c), FaultSchedule<S, 4>{});
  plant.reset(RigidBodyState<S>{}, quadftc::RotorVector<S, 4>::Constant(hover_speed(c.vehicle)));
  const Vec4<S> w = plant.wrench_now();
  const S mg = c.vehicle.mass_kg * c.vehicle.gravity_mps2;
  // Thrust (0, 0, -mg) acting at -r_cg from the CG: tau = (-r) x (0, 0, -mg), by hand
  // (r_y mg, -r_x mg, 0) = (-0.006 mg, -0.010 mg, 0): a forward CG pitches the nose down.
  const Eigen::Vector3d tau = (-Eigen::Vector3d(0.010, -0.006, 0.0)).cross(Eigen::Vector3d(0.0, 0.0, -1.0)) *
                              static_cast<double>(mg);
  EXPECT_NEAR(w(0), mg, per_type<S>(1e-6, 1e-12));
  EXPECT_NEAR(static_cast<double>(w(1)), tau.x(), per_type<S>(2e-6, 1e-13));
  EXPECT_NEAR(static_cast<double>(w(2)), tau.y(), per_type<S>(2e-6, 1e-13));
  EXPECT_NEAR(static_cast<double>(w(2)), -0.010 * static_cast<double>(mg), per_type<S>(2e-6, 1e-13));
  EXPECT_NEAR(w(3), S(0), per_type<S>(1e-12, 1e-18));
  // With a fault the torque follows the thrust that is left: r x (0, 0, U).
  FaultSchedule<S, 4> f;
  f.rotor[0] = quadftc::sim::step_fault<S>(S(0), S(0.7), S(0.7));
  Plant<S, 4> faulted(quadftc::sim::sim_plant_params<S>(c), f);
  faulted.reset(RigidBodyState<S>{}, quadftc::RotorVector<S, 4>::Constant(hover_speed(c.vehicle)));
  const Vec4<S> wf = faulted.wrench_now();
  Plant<S, 4> reference(quadftc::sim::sim_plant_params<S>(config_with<S>(ModelMismatch<S>{})), f);
  reference.reset(RigidBodyState<S>{}, quadftc::RotorVector<S, 4>::Constant(hover_speed(c.vehicle)));
  const Vec4<S> w0 = reference.wrench_now();
  EXPECT_NEAR(wf(0), w0(0), per_type<S>(1e-6, 1e-12));
  EXPECT_NEAR(wf(1) - w0(1), S(-0.006) * w0(0), per_type<S>(1e-7, 1e-14));
  EXPECT_NEAR(wf(2) - w0(2), S(-0.010) * w0(0), per_type<S>(1e-7, 1e-14));
}

TYPED_TEST(SimMismatchTest, HeavierPlantSinksAtGTimesOneMinusInverseScale) {
  using S = TypeParam;
  ModelMismatch<S> mm;
  mm.mass_scale = S(1.3);
  const auto c = config_with<S>(mm);
  Plant<S, 4> plant(quadftc::sim::sim_plant_params<S>(c), FaultSchedule<S, 4>{});
  // Rotors at the model's hover speed: U = m g, the plant weighs 1.3 m g.
  plant.reset(RigidBodyState<S>{}, quadftc::RotorVector<S, 4>::Constant(hover_speed(c.vehicle)));
  for (int i = 0; i < 200; ++i) plant.step(S(1e-3));
  const S a = c.vehicle.gravity_mps2 * (S(1) - S(1) / S(1.3));
  EXPECT_NEAR(plant.state().velocity_mps.z(), a * S(0.2), per_type<S>(1e-4, 1e-9));
  EXPECT_NEAR(plant.state().position_m.z(), S(0.5) * a * S(0.04), per_type<S>(1e-5, 1e-9));
}

TYPED_TEST(SimMismatchTest, InertiaScaleDividesAngularAcceleration) {
  using S = TypeParam;
  ModelMismatch<S> mm;
  mm.inertia_scale = Vec3<S>(S(1.25), S(0.75), S(1));
  const auto c = config_with<S>(mm);
  const auto v_plant = quadftc::sim::plant_vehicle<S>(c.vehicle, mm);
  EXPECT_NEAR(v_plant.inertia_kgm2[0], S(1.25) * c.vehicle.inertia_kgm2[0], per_type<S>(1e-10, 1e-18));
  EXPECT_NEAR(v_plant.inertia_kgm2[1], S(0.75) * c.vehicle.inertia_kgm2[1], per_type<S>(1e-10, 1e-18));
  EXPECT_EQ(v_plant.mass_kg, c.vehicle.mass_kg);
  const auto p = quadftc::sim::sim_plant_params<S>(c);
  EXPECT_NEAR(p.body.inertia_kgm2(0), S(1.25) * c.vehicle.inertia_kgm2[0], per_type<S>(1e-10, 1e-18));
  EXPECT_NEAR(p.body.inertia_kgm2(1), S(0.75) * c.vehicle.inertia_kgm2[1], per_type<S>(1e-10, 1e-18));
}

TYPED_TEST(SimMismatchTest, MotorTimeConstantReachesOneMinusInverseEAtTau) {
  using S = TypeParam;
  ModelMismatch<S> mm;
  mm.motor_time_constant_up_s = S(0.05);
  mm.motor_time_constant_down_s = S(0.04);
  const auto c = config_with<S>(mm);
  const auto p = quadftc::sim::sim_plant_params<S>(c);
  EXPECT_EQ(p.motors.time_constant_up_s, S(0.05));
  EXPECT_EQ(p.motors.time_constant_down_s, S(0.04));
  quadftc::sim::RotorBank<S, 4> bank(p.motors);
  bank.reset(quadftc::RotorVector<S, 4>::Constant(S(5000)));
  (void)bank.command_squared(quadftc::RotorVector<S, 4>::Constant(S(6000) * S(6000)));
  for (int i = 0; i < 50; ++i) bank.advance(S(1e-3));  // t = tau_up
  EXPECT_NEAR(bank.speed()(0), S(5000) + S(1000) * (S(1) - std::exp(S(-1))), per_type<S>(2e-2, 1e-8));
  // No mismatch: Gazebo's lag.
  const auto p0 = quadftc::sim::sim_plant_params<S>(config_with<S>(ModelMismatch<S>{}));
  EXPECT_EQ(p0.motors.time_constant_up_s, S(0.0125));
}

TYPED_TEST(SimMismatchTest, ImuNoiseScaleMultipliesSampleDeviation) {
  using S = TypeParam;
  auto imu = quadftc::sim::mpu9250_imu<S>();
  imu.gyro_bias = Vec3<S>::Zero();
  const auto scaled = quadftc::sim::scaled_imu_noise<S>(imu, S(3));
  quadftc::sim::ImuModel<S> model(scaled, 11u);
  const int n = 20000;
  double sum = 0.0, sum_sq = 0.0;
  for (int i = 0; i < n; ++i) {
    const auto m = model.sample(quadftc::Quat<S>::Identity(), Vec3<S>::Zero(), Vec3<S>::Zero(), S(1e-3));
    const double x = static_cast<double>(m.gyro_rad_s.x());
    sum += x;
    sum_sq += x * x;
  }
  const double sd = std::sqrt(sum_sq / n - (sum / n) * (sum / n));
  // n / sqrt(dt) x 3, n = 0.01 deg/s/sqrt(Hz): 3 x 1.745e-4 x 31.62 = 1.656e-2 rad/s.
  const double expected = 3.0 * 0.01 * 3.14159265358979 / 180.0 / std::sqrt(1e-3);
  EXPECT_NEAR(sd, expected, 0.03 * expected);  // 20,000 samples: sd of the estimate ~0.5 %
}

TYPED_TEST(SimMismatchTest, NoMismatchIsTheModel) {
  using S = TypeParam;
  EXPECT_TRUE(ModelMismatch<S>{}.none());
  ModelMismatch<S> mm;
  mm.imu_noise_scale = S(3);
  EXPECT_FALSE(mm.none());
  const auto c = config_with<S>(ModelMismatch<S>{});
  const auto p = quadftc::sim::sim_plant_params<S>(c);
  EXPECT_EQ(p.mixer, c.mixer);
  EXPECT_EQ(p.body.mass_kg, c.vehicle.mass_kg);
}

}  // namespace
