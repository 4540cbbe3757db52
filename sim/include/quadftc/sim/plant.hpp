#pragma once
/// @file sim/plant.hpp
/// @brief The simulated vehicle: rigid body + rotor lag + fault schedule, driven by a
/// zero-order-held squared-speed command.
///
/// Conventions: as rigid_body.hpp (NED, FRD, scalar-first quaternion) and motors.hpp
/// (speeds in the unit of rho, rpm for the paper's presets). The rotor wrench is the
/// library's own model: w = faulted_effectiveness(M, alpha(t), beta(t)) * Omega^2
/// (mixer.hpp, eqs. 11-15), with the true (scheduled) alpha, beta and the lagged speeds.
/// One control period is split into `substeps` RK4 steps; within each, the wrench varies
/// linearly between its values at the ends of the substep.
/// Rotor gyroscopic terms (body.rotor_inertia_kgm2 > 0): rotor s spins counter-clockwise
/// seen from above when its yaw entry M(3, s) > 0 (mixer.hpp's sign rule), i.e. its angular
/// velocity points up, along -z_B, so h_r = -J_r sum_s sign(M(3, s)) Omega_s e_z (FRD);
/// a lost rotor (alpha = 0) is taken as stopped.
/// Where a fault acts (FaultSite): on the rotor (default), the speeds follow the command and
/// the coefficients are alpha rho, beta kappa; on the motor, the motor reaches only
/// sqrt(alpha) of its commanded speed (its squared-speed command is scaled by alpha) and the
/// coefficients are rho, (beta / alpha) kappa. The wrench per squared command is the same
/// both ways; only measured rotor speeds (ESC telemetry) tell them apart (docs/simulation.md).

#include <cstdint>

#include "quadftc/mixer.hpp"
#include "quadftc/params.hpp"
#include "quadftc/sim/faults.hpp"
#include "quadftc/sim/motors.hpp"
#include "quadftc/sim/rigid_body.hpp"
#include "quadftc/status.hpp"
#include "quadftc/types.hpp"

namespace quadftc::sim {

/// Where the schedule's alpha, beta act (see the file comment).
enum class FaultSite : std::uint8_t { rotor, motor };

/// Everything that defines the plant.
template <typename Scalar, int N>
struct PlantParams {
  RigidBodyParams<Scalar> body;
  MotorParams<Scalar> motors;
  Effectiveness<Scalar, N> mixer;  ///< healthy M (mixer_matrix / plus_mixer / x_mixer)
  int substeps;                    ///< RK4 steps per call of step(); >= 1
  FaultSite fault_site;            ///< where the faults act
};

/// Rigid body and motor parameters from the library's VehicleParams, with Gazebo's lags
/// and an optional horizontal linear drag [1/s] (rigid_body.hpp; 0: the paper's model).
template <typename Scalar>
[[nodiscard]] inline PlantParams<Scalar, 4> plant_params(const VehicleParams<Scalar>& v, const Mat4<Scalar>& mixer,
                                                         int substeps = 1, Scalar drag_per_s = Scalar(0)) noexcept {
  return PlantParams<Scalar, 4>{
      RigidBodyParams<Scalar>{v.mass_kg, Vec3<Scalar>(v.inertia_kgm2[0], v.inertia_kgm2[1], v.inertia_kgm2[2]),
                              v.gravity_mps2, Vec3<Scalar>(drag_per_s, drag_per_s, Scalar(0))},
      gazebo_motor_lag<Scalar>(v.rotor_speed_min, v.rotor_speed_max), mixer, substeps, FaultSite::rotor};
}

/// The simulated vehicle.
/// Invariant: time only advances by step(); the command is held between calls (ZOH).
template <typename Scalar, int N>
class Plant {
 public:
  using Vector = RotorVector<Scalar, N>;

  Plant(const PlantParams<Scalar, N>& params, const FaultSchedule<Scalar, N>& faults) noexcept
      : params_(params), faults_(faults), body_(params.body), rotors_(params.motors) {
    substeps_ = params.substeps >= 1 ? params.substeps : 1;
  }

  /// Set the initial state; rotors start at `speed` and hold it as their command.
  void reset(const RigidBodyState<Scalar>& state, const Vector& speed, Scalar t0 = Scalar(0)) noexcept {
    state_ = state;
    rotors_.reset(speed);
    time_s_ = t0;
    time_carry_ = Scalar(0);
  }

  /// Hold a squared-speed command until the next call (zero-order hold).
  /// With motor faults the motor is commanded alpha(t) omega_sq (t: now), after the limits.
  [[nodiscard]] Status command(const Vector& omega_sq) noexcept {
    const Status st = rotors_.command_squared(omega_sq);
    if (params_.fault_site == FaultSite::motor) rotors_.scale_command(faults_.alpha(time_s_).cwiseSqrt());
    return st;
  }

  /// Advance the plant by dt [s] (substeps RK4 steps).
  void step(Scalar dt) noexcept {
    const Scalar h = dt / static_cast<Scalar>(substeps_);
    for (int i = 0; i < substeps_; ++i) {
      const Vec4<Scalar> w_start = wrench_at(time_s_);
      const Vector speed_start = rotors_.speed();
      rotors_.advance(h);
      const Scalar t_end = advanced_time(h);
      const Vec4<Scalar> w_end = wrench_at(t_end);
      // Both ends with the faults at the end: a rotor lost in this substep takes its
      // momentum with it (no reaction impulse from the loss itself).
      const Vector alpha_end = rotor_alpha(t_end);
      const Vec3<Scalar> h_start = rotor_momentum(alpha_end, speed_start);
      const Vec3<Scalar> h_end = rotor_momentum(alpha_end, rotors_.speed());
      state_ = body_.step(state_, w_start, w_end, h, h_start, h_end);
      time_s_ = t_end;
    }
  }

  /// Angular momentum of the rotors about body z now [kg m^2/s], FRD (zero without rotor
  /// inertia).
  [[nodiscard]] Vec3<Scalar> rotor_momentum() const noexcept {
    return rotor_momentum(rotor_alpha(time_s_), rotors_.speed());
  }

  /// Rotor wrench now (true faults, current speeds).
  [[nodiscard]] Vec4<Scalar> wrench_now() const noexcept { return wrench_at(time_s_); }
  /// Specific force an ideal accelerometer reads now, FRD [m/s^2].
  [[nodiscard]] Vec3<Scalar> specific_force_body() const noexcept {
    return body_.specific_force_body(state_, wrench_now());
  }
  /// True effectiveness of the rotors' squared speeds: B(alpha(t), beta(t)) with rotor
  /// faults, B(1, beta(t) / alpha(t)) with motor faults (a stopped motor: B(1, 1)).
  [[nodiscard]] Effectiveness<Scalar, N> effectiveness_at(Scalar t) const noexcept {
    if (params_.fault_site == FaultSite::rotor) {
      return faulted_effectiveness<Scalar, N>(params_.mixer, faults_.alpha(t), faults_.beta(t));
    }
    const Vector alpha = faults_.alpha(t);
    const Vector beta = faults_.beta(t);
    Vector drag = Vector::Ones();
    for (int s = 0; s < N; ++s) {
      if (alpha(s) > Scalar(0)) drag(s) = beta(s) / alpha(s);
    }
    return faulted_effectiveness<Scalar, N>(params_.mixer, Vector::Ones(), drag);
  }

  [[nodiscard]] const RigidBodyState<Scalar>& state() const noexcept { return state_; }
  [[nodiscard]] Scalar time_s() const noexcept { return time_s_; }
  [[nodiscard]] const RotorBank<Scalar, N>& rotors() const noexcept { return rotors_; }
  [[nodiscard]] const RigidBody<Scalar>& body() const noexcept { return body_; }
  [[nodiscard]] const FaultSchedule<Scalar, N>& faults() const noexcept { return faults_; }
  [[nodiscard]] const PlantParams<Scalar, N>& params() const noexcept { return params_; }

 private:
  // time_s_ + h with compensated (Kahan) summation, so float time keeps its resolution
  // over long runs; updates the carry.
  Scalar advanced_time(Scalar h) noexcept {
    const Scalar y = h - time_carry_;
    const Scalar t = time_s_ + y;
    time_carry_ = (t - time_s_) - y;
    return t;
  }

  // The alpha of the rotor itself: with motor faults the rotor is whole (its speed shows the
  // fault), so only a rotor fault with alpha = 0 stops it.
  [[nodiscard]] Vector rotor_alpha(Scalar t) const noexcept {
    return params_.fault_site == FaultSite::rotor ? faults_.alpha(t) : Vector::Ones();
  }

  [[nodiscard]] Vec3<Scalar> rotor_momentum(const Vector& alpha, const Vector& speed) const noexcept {
    Vec3<Scalar> h = Vec3<Scalar>::Zero();
    const Scalar jr = params_.body.rotor_inertia_kgm2;
    if (!(jr > Scalar(0))) return h;
    for (int s = 0; s < N; ++s) {
      if (!(alpha(s) > Scalar(0))) continue;  // a lost rotor is stopped
      const Scalar spin = params_.mixer(3, s) > Scalar(0) ? Scalar(1) : Scalar(-1);
      h.z() -= jr * spin * speed(s);
    }
    return h;
  }

  [[nodiscard]] Vec4<Scalar> wrench_at(Scalar t) const noexcept {
    return wrench<Scalar, N>(effectiveness_at(t), rotors_.speed_squared());
  }

  PlantParams<Scalar, N> params_;
  FaultSchedule<Scalar, N> faults_;
  RigidBody<Scalar> body_;
  RotorBank<Scalar, N> rotors_;
  RigidBodyState<Scalar> state_{};
  Scalar time_s_ = Scalar(0);
  Scalar time_carry_ = Scalar(0);
  int substeps_ = 1;
};

}  // namespace quadftc::sim
