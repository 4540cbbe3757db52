// Closed-loop check of "yaw traded for thrust" (docs/allocation.md): the paper testbed in
// altitude-hold mode, rotor 1 loses thrust and drag at t = 1 s (alpha_1 = beta_1 = 0.7).
// The zero-yaw-torque ceiling, 4 x 0.7 x rho x Omega_max^2 = 2.86 N, is below m g = 3.02 N,
// so only an allocator that gives up yaw can hold altitude. The adaptive law (which learns
// the fault) and the nominal law (which does not) fly with the default priority
// roll_pitch_thrust_yaw; the reference is the same run with yaw ranked above thrust
// (roll_pitch_yaw_thrust), which keeps zero yaw torque and sinks.

#include <algorithm>
#include <cstdio>
#include <utility>

#include "quadftc/sim/closed_loop.hpp"
#include "quadftc/sim/controllers.hpp"
#include "test_support.hpp"

namespace {

namespace sim = quadftc::sim;

struct Flight {
  double altitude_lost_m;  // largest descent below the start (NED z, positive down)
  double final_tilt_deg;
  double final_yaw_rate_rad_s;
  double thrust_reduced_fraction;  // of the steps after the fault
  double yaw_reduced_fraction;
  bool finite;
};

template <class Controller>
Flight fly(const Controller& controller, quadftc::AxisPriority priority, double fault_k, double duration_s) {
  sim::Scenario<double> scenario = sim::make_scenario<double>(sim::ScenarioId::exp1, 1.0, duration_s);
  scenario.faults.rotor[0] = sim::step_fault<double>(1.0, fault_k, fault_k);
  sim::SimConfig<double> config = sim::default_config<double>(scenario, 1u);
  config.altitude_loop = true;
  config.priority = priority;
  config.trade_yaw_for_thrust = true;
  sim::ClosedLoop<double, Controller> loop(config, controller);
  Flight f{0.0, 0.0, 0.0, 0.0, 0.0, true};
  long after = 0;
  for (long i = 0; i < loop.step_count(); ++i) {
    const sim::StepRecord<double> r = loop.step();
    f.altitude_lost_m = std::max(f.altitude_lost_m, r.position_z_m);
    f.final_yaw_rate_rad_s = r.body_rate_rad_s.z();
    if (r.t_s <= 1.0) continue;
    ++after;
    const auto status = static_cast<quadftc::Status>(r.status);
    f.thrust_reduced_fraction += quadftc::has(status, quadftc::Status::thrust_reduced) ? 1.0 : 0.0;
    f.yaw_reduced_fraction += quadftc::has(status, quadftc::Status::yaw_reduced) ? 1.0 : 0.0;
  }
  f.thrust_reduced_fraction /= double(after);
  f.yaw_reduced_fraction /= double(after);
  f.final_tilt_deg = loop.last_tilt_deg();
  f.finite = !loop.ever_non_finite();
  return f;
}

TEST(SimYawTrade, RotorOneAtSevenTenthsHoldsAltitudeByGivingUpYaw) {
  const double duration_s = 8.0;
  const auto adaptive = sim::make_adaptive<double>(false, true);
  const auto nominal = sim::make_nominal<double>(false, true);
  const Flight keep = fly(adaptive, quadftc::AxisPriority::roll_pitch_thrust_yaw, 0.7, duration_s);
  const Flight keep_nominal = fly(nominal, quadftc::AxisPriority::roll_pitch_thrust_yaw, 0.7, duration_s);
  const Flight yaw_first = fly(adaptive, quadftc::AxisPriority::roll_pitch_yaw_thrust, 0.7, duration_s);
  for (const auto& [name, f] : {std::pair<const char*, Flight>{"adaptive", keep}, {"nominal", keep_nominal},
                                 {"adaptive, yaw above thrust", yaw_first}}) {
    std::printf("%-27s altitude lost %.3f m, tilt at end %.1f deg, yaw rate at end %.2f rad/s, "
                "thrust_reduced %.0f %%, yaw_reduced %.0f %% of the steps after the fault\n",
                name, f.altitude_lost_m, f.final_tilt_deg, f.final_yaw_rate_rad_s, 100.0 * f.thrust_reduced_fraction,
                100.0 * f.yaw_reduced_fraction);
  }
  EXPECT_TRUE(keep.finite && keep_nominal.finite && yaw_first.finite);
  EXPECT_LE(keep.altitude_lost_m, 1.0);  // the target for a single rotor at 0.7
  EXPECT_LE(keep_nominal.altitude_lost_m, 1.0);
  // The trade is reported: yaw short, thrust met, on most steps after the fault.
  EXPECT_GT(keep.yaw_reduced_fraction, 0.5);
  EXPECT_LT(keep.thrust_reduced_fraction, 0.1);
  // Without the trade the thrust deficit m g - 2.86 N = 0.16 N (0.52 m/s^2 on 308 g) sinks it.
  EXPECT_GT(yaw_first.altitude_lost_m, 3.0);
}

}  // namespace
