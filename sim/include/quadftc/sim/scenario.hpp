#pragma once
/// @file sim/scenario.hpp
/// @brief The named fault scenarios (the paper's Experiments 1 and 2 and the
/// cases it lists as future work), as plain data shared by the CLI and the M7 firmware.
///
/// Conventions: times in seconds from the start of the run; faults as in faults.hpp
/// (alpha_s scales rotor s's thrust coefficient, beta_s its torque coefficient); rotor
/// index s = rotor number - 1 of the paper's "+" frame (1 front, 2 right, 3 rear, 4 left).
/// Every scenario starts in hover, level unless stated, with the rotors at hover speed.
/// The paper's experiments "reduce the rotation speed to 80 %" but set alpha = beta = 0.8
/// (Section 6.2); exp1/exp2 follow the equations, speed-loss is the k^2 reading
/// (eq. 12; docs/simulation.md). A scenario may also carry a setpoint schedule (an attitude manoeuvre,
/// an altitude change): piecewise linear in ZYX Euler angles and p_z between knots sorted by
/// time, the level hover setpoint (q_d = 1, p_zd = 0) before the first knot, the last knot's
/// value after the last; two knots at the same time make a step.

#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <limits>

#include "quadftc/backstepping.hpp"
#include "quadftc/quaternion.hpp"
#include "quadftc/sim/faults.hpp"
#include "quadftc/types.hpp"

namespace quadftc::sim {

enum class ScenarioId : std::uint8_t {
  exp1,             ///< alpha1 = beta1 = 0.8 at t_af (Experiment 1, Fig. 10)
  exp2,             ///< alpha1 = beta1 = 0.8, alpha2 = beta2 = 0.9 at t_af (Experiment 2, Fig. 12)
  prop_damage,      ///< alpha1 = 0.7, beta1 = 0.85: thrust and drag lost unequally
  speed_loss,       ///< rotor 1 at 80 % speed: alpha1 = beta1 = 0.64, beyond the rotor limit with yaw
  three_rotors,     ///< rotors 1-3 faulted (0.8, 0.9, 0.85)
  four_rotors,      ///< all rotors faulted (0.8, 0.9, 0.85, 0.9)
  no_fault_tilt20,  ///< released at 20 deg tilt, no fault: the estimates must not drift
  rotor_loss,       ///< rotor 1 stops (alpha1 = beta1 = 0): where the method ends
};

inline constexpr int kScenarioCount = 8;

/// One knot of a setpoint schedule.
template <typename Scalar>
struct SetpointKnot {
  Scalar t_s = Scalar(0);
  Scalar roll_rad = Scalar(0);   ///< ZYX Euler angles of q_d
  Scalar pitch_rad = Scalar(0);
  Scalar yaw_rad = Scalar(0);
  Scalar position_z_m = Scalar(0);  ///< p_zd, NED (altitude mode only)
};

/// Largest number of knots of a setpoint schedule.
inline constexpr int kMaxSetpointKnots = 12;

/// Setpoint over time (file comment); no knots: level hover throughout.
template <typename Scalar>
struct SetpointSchedule {
  std::array<SetpointKnot<Scalar>, static_cast<std::size_t>(kMaxSetpointKnots)> knots{};
  int knot_count = 0;

  [[nodiscard]] bool empty() const noexcept { return knot_count <= 0; }

  /// The interpolated knot at time t (all zero before the first knot).
  [[nodiscard]] SetpointKnot<Scalar> knot_at(Scalar t) const noexcept {
    const int n = knot_count < kMaxSetpointKnots ? knot_count : kMaxSetpointKnots;
    SetpointKnot<Scalar> out{};
    out.t_s = t;
    // cppcheck-suppress knownConditionTrueFalse ; knot_count is set by the caller, not always 0
    if (n <= 0 || !(t >= knots[0].t_s)) return out;
    for (int i = 1; i < n; ++i) {
      const SetpointKnot<Scalar>& b = knots[static_cast<std::size_t>(i)];
      if (t < b.t_s) {
        const SetpointKnot<Scalar>& a = knots[static_cast<std::size_t>(i - 1)];
        const Scalar span = b.t_s - a.t_s;
        const Scalar f = span > Scalar(0) ? (t - a.t_s) / span : Scalar(1);
        out.roll_rad = a.roll_rad + f * (b.roll_rad - a.roll_rad);
        out.pitch_rad = a.pitch_rad + f * (b.pitch_rad - a.pitch_rad);
        out.yaw_rad = a.yaw_rad + f * (b.yaw_rad - a.yaw_rad);
        out.position_z_m = a.position_z_m + f * (b.position_z_m - a.position_z_m);
        return out;
      }
    }
    out = knots[static_cast<std::size_t>(n - 1)];
    out.t_s = t;
    return out;
  }

  /// Rates of the ZYX Euler angles at time t [rad/s]: the slope of the segment t is in
  /// (t_i <= t < t_i+1), zero before the first knot and from the last one on.
  [[nodiscard]] Vec3<Scalar> euler_rates_at(Scalar t) const noexcept {
    const int n = knot_count < kMaxSetpointKnots ? knot_count : kMaxSetpointKnots;
    // cppcheck-suppress knownConditionTrueFalse ; knot_count is set by the caller, not always 0
    if (n <= 0 || !(t >= knots[0].t_s)) return Vec3<Scalar>::Zero();
    for (int i = 1; i < n; ++i) {
      const SetpointKnot<Scalar>& b = knots[static_cast<std::size_t>(i)];
      if (t < b.t_s) {
        const SetpointKnot<Scalar>& a = knots[static_cast<std::size_t>(i - 1)];
        const Scalar span = b.t_s - a.t_s;
        if (!(span > Scalar(0))) return Vec3<Scalar>::Zero();
        return Vec3<Scalar>(b.roll_rad - a.roll_rad, b.pitch_rad - a.pitch_rad, b.yaw_rad - a.yaw_rad) / span;
      }
    }
    return Vec3<Scalar>::Zero();
  }

  /// The controller's setpoint at time t: q_d of the interpolated Euler angles and, with
  /// `feed_forward`, its body rate omega_d and d omega_d / dt (Setpoint). With the Euler rates
  /// (phi', theta', psi') constant on a segment, omega_d = (phi' - s_theta psi',
  /// c_phi theta' + s_phi c_theta psi', -s_phi theta' + c_phi c_theta psi') and its derivative
  /// follows by the chain rule; the rate steps at the knots are not differentiated.
  [[nodiscard]] Setpoint<Scalar> at(Scalar t, bool feed_forward = true) const noexcept {
    const SetpointKnot<Scalar> k = knot_at(t);
    Setpoint<Scalar> sp{};
    sp.attitude = from_euler_zyx<Scalar>(k.roll_rad, k.pitch_rad, k.yaw_rad);
    sp.position_z_m = k.position_z_m;
    if (!feed_forward) return sp;
    const Vec3<Scalar> e = euler_rates_at(t);
    const Scalar sf = std::sin(k.roll_rad), cf = std::cos(k.roll_rad);
    const Scalar st = std::sin(k.pitch_rad), ct = std::cos(k.pitch_rad);
    const Scalar df = e.x(), dth = e.y(), dp = e.z();
    sp.body_rate_rad_s << df - st * dp, cf * dth + sf * ct * dp, -sf * dth + cf * ct * dp;
    sp.body_accel_rad_s2 << -ct * dth * dp,                             //
        -sf * df * dth + cf * df * ct * dp - sf * st * dth * dp,          //
        -cf * df * dth - sf * df * ct * dp - cf * st * dth * dp;
    return sp;
  }
};

/// A scenario: the fault schedule, the setpoint schedule and the initial condition.
template <typename Scalar>
struct Scenario {
  ScenarioId id = ScenarioId::exp1;
  const char* name = "";         ///< CLI name
  const char* description = "";  ///< one line
  FaultSchedule<Scalar, 4> faults{};
  Scalar fault_time_s = std::numeric_limits<Scalar>::infinity();  ///< t_af; infinity when there is no fault
  Scalar duration_s = Scalar(15);      ///< default run length
  Scalar initial_roll_rad = Scalar(0);  ///< initial ZYX attitude of the released vehicle
  Scalar initial_pitch_rad = Scalar(0);
  Scalar initial_yaw_rad = Scalar(0);
  SetpointSchedule<Scalar> setpoint{};  ///< empty: level hover
};

/// Default fault time and run length of every scenario [s].
template <typename Scalar>
[[nodiscard]] constexpr Scalar default_fault_time_s() noexcept {
  return Scalar(5);
}
template <typename Scalar>
[[nodiscard]] constexpr Scalar default_duration_s() noexcept {
  return Scalar(15);
}

/// CLI name of a scenario.
[[nodiscard]] constexpr const char* scenario_name(ScenarioId id) noexcept {
  switch (id) {
    case ScenarioId::exp1: return "exp1";
    case ScenarioId::exp2: return "exp2";
    case ScenarioId::prop_damage: return "prop-damage";
    case ScenarioId::speed_loss: return "speed-loss";
    case ScenarioId::three_rotors: return "three-rotors";
    case ScenarioId::four_rotors: return "four-rotors";
    case ScenarioId::no_fault_tilt20: return "no-fault-tilt20";
    case ScenarioId::rotor_loss: return "rotor-loss";
  }
  return "?";
}

/// Scenario id from its CLI name; false when unknown.
[[nodiscard]] inline bool scenario_from_name(const char* name, ScenarioId& id) noexcept {
  if (name == nullptr) return false;
  for (int i = 0; i < kScenarioCount; ++i) {
    const auto candidate = static_cast<ScenarioId>(i);
    if (std::strcmp(name, scenario_name(candidate)) == 0) {
      id = candidate;
      return true;
    }
  }
  return false;
}

/// The scenario's definition with fault time t_af and run length (defaults above).
template <typename Scalar>
[[nodiscard]] inline Scenario<Scalar> make_scenario(ScenarioId id, Scalar t_af = default_fault_time_s<Scalar>(),
                                                    Scalar duration_s = default_duration_s<Scalar>()) noexcept {
  Scenario<Scalar> s{};
  s.id = id;
  s.name = scenario_name(id);
  s.fault_time_s = t_af;
  s.duration_s = duration_s;
  auto& r = s.faults.rotor;
  switch (id) {
    case ScenarioId::exp1:
      s.description = "Experiment 1: alpha1 = beta1 = 0.8 at t_af";
      r[0] = step_fault<Scalar>(t_af, Scalar(0.8), Scalar(0.8));
      break;
    case ScenarioId::exp2:
      s.description = "Experiment 2: alpha1 = beta1 = 0.8, alpha2 = beta2 = 0.9 at t_af";
      r[0] = step_fault<Scalar>(t_af, Scalar(0.8), Scalar(0.8));
      r[1] = step_fault<Scalar>(t_af, Scalar(0.9), Scalar(0.9));
      break;
    case ScenarioId::prop_damage:
      s.description = "propeller damage: alpha1 = 0.7, beta1 = 0.85 at t_af";
      r[0] = step_fault<Scalar>(t_af, Scalar(0.7), Scalar(0.85));
      break;
    case ScenarioId::speed_loss:
      s.description = "rotor 1 at 80 % speed: alpha1 = beta1 = 0.64 at t_af";
      r[0] = speed_loss<Scalar>(t_af, Scalar(0.8));
      break;
    case ScenarioId::three_rotors:
      s.description = "three faulted rotors: alpha = beta = (0.8, 0.9, 0.85, 1) at t_af";
      r[0] = step_fault<Scalar>(t_af, Scalar(0.8), Scalar(0.8));
      r[1] = step_fault<Scalar>(t_af, Scalar(0.9), Scalar(0.9));
      r[2] = step_fault<Scalar>(t_af, Scalar(0.85), Scalar(0.85));
      break;
    case ScenarioId::four_rotors:
      s.description = "four faulted rotors: alpha = beta = (0.8, 0.9, 0.85, 0.9) at t_af";
      r[0] = step_fault<Scalar>(t_af, Scalar(0.8), Scalar(0.8));
      r[1] = step_fault<Scalar>(t_af, Scalar(0.9), Scalar(0.9));
      r[2] = step_fault<Scalar>(t_af, Scalar(0.85), Scalar(0.85));
      r[3] = step_fault<Scalar>(t_af, Scalar(0.9), Scalar(0.9));
      break;
    case ScenarioId::no_fault_tilt20:
      s.description = "no fault, released at 20 deg roll";
      s.fault_time_s = std::numeric_limits<Scalar>::infinity();
      s.initial_roll_rad = Scalar(20) * Constants<Scalar>::deg_to_rad();
      break;
    case ScenarioId::rotor_loss:
      s.description = "rotor 1 lost completely at t_af (beyond what the method handles)";
      r[0] = complete_loss<Scalar>(t_af);
      break;
  }
  return s;
}

}  // namespace quadftc::sim
