// Tests of sim/plant.hpp: hover at the analytic hover speed sqrt(m g / (4 rho)), and the
// signs of roll, pitch and yaw acceleration after a step on one rotor, derived here from
// the rotor's position and spin direction alone (not from the mixer under test).

#include "quadftc/sim/plant.hpp"

#include <array>
#include <cmath>

#include "quadftc/presets.hpp"
#include "test_support.hpp"

namespace {

using quadftc::Mat4;
using quadftc::Vec3;
using quadftc::Vec4;
using quadftc::test::per_type;
using quadftc::sim::FaultSchedule;
using quadftc::sim::Plant;
using quadftc::sim::RigidBodyState;

template <typename Scalar>
class SimPlantTest : public ::testing::Test {};
TYPED_TEST_SUITE(SimPlantTest, quadftc::test::Scalars, quadftc::test::ScalarNames);

// A rotor described the way an airframe drawing does: where it is, and which way it
// turns seen from above.
struct RotorDrawing {
  double x, y;
  bool clockwise_from_above;
};

template <typename S>
int sign(S v) {
  return (v > S(0)) - (v < S(0));
}

// Expected signs of (roll, pitch, yaw) acceleration when one rotor speeds up. Thrust
// (0, 0, -dT) at (x, y, 0) gives torque r x F; the drag reaction opposes the rotor's spin,
// and a rotor turning clockwise seen from above spins about +z (down) of FRD, so its
// reaction torque on the body is about -z.
std::array<int, 3> expected_signs(const RotorDrawing& r) {
  const Eigen::Vector3d torque = Eigen::Vector3d(r.x, r.y, 0.0).cross(Eigen::Vector3d(0.0, 0.0, -1.0));
  const int yaw = r.clockwise_from_above ? -1 : +1;
  return {sign(torque.x()), sign(torque.y()), yaw};
}

template <typename S>
void check_single_rotor_steps(const Mat4<S>& mixer, const std::array<RotorDrawing, 4>& drawing) {
  const auto v = quadftc::presets::paper_testbed<S>();
  const S hover = std::sqrt(v.mass_kg * v.gravity_mps2 / (S(4) * v.thrust_coeff));
  for (int s = 0; s < 4; ++s) {
    Plant<S, 4> plant(quadftc::sim::plant_params<S>(v, mixer, 4), FaultSchedule<S, 4>{});
    plant.reset(RigidBodyState<S>{}, quadftc::RotorVector<S, 4>::Constant(hover));
    quadftc::RotorVector<S, 4> cmd = quadftc::RotorVector<S, 4>::Constant(hover);
    cmd(s) = S(1.05) * hover;
    (void)plant.command(cmd.cwiseAbs2());
    for (int i = 0; i < 10; ++i) plant.step(S(1e-3));
    const Vec3<S> rate = plant.state().body_rate_rad_s;
    const std::array<int, 3> want = expected_signs(drawing[static_cast<std::size_t>(s)]);
    for (int axis = 0; axis < 3; ++axis) {
      const std::size_t a = static_cast<std::size_t>(axis);
      if (want[a] == 0) {
        // No direct torque on this axis; only the second-order omega x J omega coupling.
        EXPECT_LT(std::abs(rate(axis)), S(1e-2) * rate.norm()) << "rotor " << s << " axis " << axis;
      } else {
        EXPECT_EQ(sign(rate(axis)), want[a]) << "rotor " << s << " axis " << axis;
      }
    }
    // The vehicle climbs (NED: v_z < 0) from the extra thrust.
    EXPECT_LT(plant.state().velocity_mps.z(), S(0));
  }
}

TYPED_TEST(SimPlantTest, HoversAtAnalyticHoverSpeed) {
  using S = TypeParam;
  const auto v = quadftc::presets::paper_testbed<S>();
  // m g / (4 rho) with Table 1: 0.308 * 9.80665 / (4 * 5.21e-9) = 1.4493e8 rpm^2.
  const S hover = std::sqrt(S(0.308) * S(9.80665) / (S(4) * S(5.21e-9)));
  EXPECT_NEAR(hover, S(12039), S(2));  // docs/design.md §7.2 quotes 12,041 rpm (rounded g)
  Plant<S, 4> plant(quadftc::sim::plant_params<S>(v, quadftc::plus_mixer<S>(v), 2), FaultSchedule<S, 4>{});
  plant.reset(RigidBodyState<S>{}, quadftc::RotorVector<S, 4>::Constant(hover));
  (void)plant.command(quadftc::RotorVector<S, 4>::Constant(hover * hover));
  for (int i = 0; i < 2000; ++i) plant.step(S(1e-3));
  EXPECT_NEAR(plant.time_s(), S(2), per_type<S>(1e-5, 1e-12));
  EXPECT_LE(plant.state().velocity_mps.norm(), per_type<S>(2e-3, 1e-9));
  EXPECT_LE(plant.state().body_rate_rad_s.norm(), per_type<S>(1e-3, 1e-9));
  // Accelerometer reading in hover: (0, 0, -g).
  EXPECT_LE((plant.specific_force_body() - Vec3<S>(S(0), S(0), -S(9.80665))).norm(), per_type<S>(1e-4, 1e-10));

  // 1 % above hover speed: thrust grows by 1.01^2, so the vehicle climbs at 0.0201 g.
  Plant<S, 4> climb(quadftc::sim::plant_params<S>(v, quadftc::plus_mixer<S>(v), 1), FaultSchedule<S, 4>{});
  climb.reset(RigidBodyState<S>{}, quadftc::RotorVector<S, 4>::Constant(S(1.01) * hover));
  for (int i = 0; i < 1000; ++i) climb.step(S(1e-3));
  EXPECT_NEAR(climb.state().velocity_mps.z(), -(S(1.0201) - S(1)) * S(9.80665), per_type<S>(1e-4, 1e-9));
}

TYPED_TEST(SimPlantTest, SingleRotorStepSignsPlusFrame) {
  using S = TypeParam;
  // The paper's "+" frame (docs/design.md §4): 1 front, 2 right, 3 rear, 4 left; 1 and 3 turn
  // clockwise, 2 and 4 counter-clockwise.
  const std::array<RotorDrawing, 4> drawing{{{0.115, 0.0, true}, {0.0, 0.115, false}, {-0.115, 0.0, true},
                                             {0.0, -0.115, false}}};
  check_single_rotor_steps<S>(quadftc::plus_mixer<S>(quadftc::presets::paper_testbed<S>()), drawing);
}

TYPED_TEST(SimPlantTest, SingleRotorStepSignsXFrame) {
  using S = TypeParam;
  // PX4 quad_x: 1 front-right CCW, 2 rear-left CCW, 3 front-left CW, 4 rear-right CW.
  const double a = 0.115 / std::sqrt(2.0);
  const std::array<RotorDrawing, 4> drawing{{{a, a, false}, {-a, -a, false}, {a, -a, true}, {-a, a, true}}};
  check_single_rotor_steps<S>(quadftc::x_mixer<S>(quadftc::presets::paper_testbed<S>()), drawing);
}

TYPED_TEST(SimPlantTest, FaultScalesTheRotorWrench) {
  using S = TypeParam;
  // alpha_1 = 0.8 at t = 0.5005 s on the "+" frame at hover speed: the front rotor loses 20 %
  // of its thrust, so the nose drops (negative pitch rate) and the total thrust is
  // (3 + 0.8) / 4 of the weight.
  const auto v = quadftc::presets::paper_testbed<S>();
  const S hover = std::sqrt(v.mass_kg * v.gravity_mps2 / (S(4) * v.thrust_coeff));
  FaultSchedule<S, 4> faults;
  faults.rotor[0] = quadftc::sim::step_fault<S>(S(0.5005), S(0.8), S(0.8));
  Plant<S, 4> plant(quadftc::sim::plant_params<S>(v, quadftc::plus_mixer<S>(v), 1), faults);
  plant.reset(RigidBodyState<S>{}, quadftc::RotorVector<S, 4>::Constant(hover));
  for (int i = 0; i < 500; ++i) plant.step(S(1e-3));
  EXPECT_LE(plant.state().body_rate_rad_s.norm(), per_type<S>(1e-4, 1e-9));
  EXPECT_NEAR(plant.wrench_now()(0), v.mass_kg * v.gravity_mps2, per_type<S>(1e-5, 1e-10));
  plant.step(S(1e-3));
  EXPECT_NEAR(plant.wrench_now()(0), S(0.95) * v.mass_kg * v.gravity_mps2, per_type<S>(1e-5, 1e-10));
  EXPECT_LT(plant.state().body_rate_rad_s.y(), S(0));
  // Yaw: rotor 1 turns clockwise; with less drag, the counter-clockwise rotors win, so the
  // body yaws clockwise seen from above (positive about z down).
  EXPECT_GT(plant.state().body_rate_rad_s.z(), S(0));
}

TYPED_TEST(SimPlantTest, NoHeapUse) {
  using S = TypeParam;
  const auto v = quadftc::presets::paper_testbed<S>();
  Plant<S, 4> plant(quadftc::sim::plant_params<S>(v, quadftc::plus_mixer<S>(v), 4), FaultSchedule<S, 4>{});
  plant.reset(RigidBodyState<S>{}, quadftc::RotorVector<S, 4>::Constant(S(12000)));
  quadftc::test::NoHeap guard;
  (void)plant.command(quadftc::RotorVector<S, 4>::Constant(S(1.3e8)));
  plant.step(S(1e-3));
  EXPECT_TRUE(quadftc::all_finite(plant.state().velocity_mps));
  EXPECT_EQ(guard.allocations(), 0u);
}

}  // namespace
