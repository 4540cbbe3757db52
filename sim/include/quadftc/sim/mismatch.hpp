#pragma once
/// @file sim/mismatch.hpp
/// @brief Plant/controller parameter mismatch: the simulated vehicle differs from the model
/// the controller was built for (mass, inertia, centre of gravity, motor lag, IMU noise).
///
/// Conventions: body frame FRD; the controller's model (SimConfig::vehicle, SimConfig::mixer)
/// stays as given, only the plant and the IMU see the mismatch (docs/simulation.md).
/// - mass and inertia: the plant's are the model's times mass_scale and inertia_scale (per axis);
/// - centre of gravity: r_cg is the CG's position relative to the point the mixer's rotor arms
///   are measured from. The rotor thrust (0, 0, -U) then acts at -r_cg from the CG and adds
///   the body torque  tau_cg = (-r_cg) x (0, 0, -U) = r_cg x (0, 0, U) = (r_y U, -r_x U, 0),
///   i.e. m g x r_cg in hover (U = m g). Because U is the thrust row of B, this is a change of
///   the plant's roll and pitch rows, which scale with alpha like the rest of rows 1-3
///   (eq. 15): row_roll += r_y row_U, row_pitch -= r_x row_U. The inertia change of the shift
///   (m |r_cg|^2, parallel axes) is left to inertia_scale;
/// - motor lag: spin-up / spin-down time constants of the plant's rotors (<= 0: the Gazebo
///   default of motors.hpp);
/// - IMU noise: every noise density / standard deviation times imu_noise_scale.

#include <cstddef>

#include "quadftc/params.hpp"
#include "quadftc/sim/imu.hpp"
#include "quadftc/sim/motors.hpp"
#include "quadftc/types.hpp"

namespace quadftc::sim {

/// How the plant differs from the controller's model (defaults: none).
template <typename Scalar>
struct ModelMismatch {
  Scalar mass_scale = Scalar(1);                              ///< plant mass / model mass
  Vec3<Scalar> inertia_scale = Vec3<Scalar>::Ones();          ///< plant J / model J, per axis
  Vec3<Scalar> cg_offset_m = Vec3<Scalar>::Zero();            ///< r_cg, FRD [m]
  Scalar motor_time_constant_up_s = Scalar(0);                ///< <= 0: Gazebo default
  Scalar motor_time_constant_down_s = Scalar(0);              ///< <= 0: Gazebo default
  Scalar imu_noise_scale = Scalar(1);                         ///< factor on every IMU noise

  /// True when the plant is exactly the model.
  [[nodiscard]] bool none() const noexcept {
    return mass_scale == Scalar(1) && (inertia_scale.array() == Scalar(1)).all() &&
           (cg_offset_m.array() == Scalar(0)).all() && !(motor_time_constant_up_s > Scalar(0)) &&
           !(motor_time_constant_down_s > Scalar(0)) && imu_noise_scale == Scalar(1);
  }
};

/// The plant's vehicle: the model's with mass and inertia scaled.
template <typename Scalar>
[[nodiscard]] inline VehicleParams<Scalar> plant_vehicle(const VehicleParams<Scalar>& model,
                                                         const ModelMismatch<Scalar>& mm) noexcept {
  VehicleParams<Scalar> v = model;
  v.mass_kg = model.mass_kg * mm.mass_scale;
  for (int i = 0; i < 3; ++i) {
    v.inertia_kgm2[static_cast<std::size_t>(i)] = model.inertia_kgm2[static_cast<std::size_t>(i)] * mm.inertia_scale(i);
  }
  return v;
}

/// The plant's healthy effectiveness with the centre of gravity at r_cg (file comment).
template <typename Scalar>
[[nodiscard]] inline Mat4<Scalar> cg_offset_mixer(const Mat4<Scalar>& mixer, const Vec3<Scalar>& cg_offset_m) noexcept {
  Mat4<Scalar> m = mixer;
  m.row(1) += cg_offset_m.y() * mixer.row(0);
  m.row(2) -= cg_offset_m.x() * mixer.row(0);
  return m;
}

/// The plant's motor lag (mismatch time constants where set).
template <typename Scalar>
[[nodiscard]] inline MotorParams<Scalar> plant_motors(const MotorParams<Scalar>& model,
                                                      const ModelMismatch<Scalar>& mm) noexcept {
  MotorParams<Scalar> p = model;
  if (mm.motor_time_constant_up_s > Scalar(0)) p.time_constant_up_s = mm.motor_time_constant_up_s;
  if (mm.motor_time_constant_down_s > Scalar(0)) p.time_constant_down_s = mm.motor_time_constant_down_s;
  return p;
}

/// The IMU with its noise scaled (biases unchanged).
template <typename Scalar>
[[nodiscard]] inline ImuParams<Scalar> scaled_imu_noise(const ImuParams<Scalar>& imu, Scalar scale) noexcept {
  ImuParams<Scalar> p = imu;
  p.gyro_noise_density = imu.gyro_noise_density * scale;
  p.accel_noise_density = imu.accel_noise_density * scale;
  p.mag_noise_std = imu.mag_noise_std * scale;
  return p;
}

}  // namespace quadftc::sim
