#pragma once
/// @file madgwick.hpp
/// @brief Madgwick gradient-descent attitude filter: 6-axis (IMU) and 9-axis (MARG) updates.
///
/// Reference: S. O. H. Madgwick, "An efficient orientation filter for inertial and
/// inertial/magnetic sensor arrays", internal report, University of Bristol, 2010
/// (cited below as "report"; sections, since the equation numbering differs between
/// copies of the report).
///
/// Conventions (docs/design.md §2, §8):
/// - q = (r0, r), scalar first, Hamilton product, rotating body (sensor) vectors into the
///   earth frame: v_E = R(q) v_B. q_dot = 1/2 q (x) (0, omega), omega in the body frame.
/// - EarthFrame::ned (default): earth NED, body FRD. Level at rest the accelerometer reads
///   specific force (0, 0, -g), so the gravity reference is (0, 0, -1).
/// - EarthFrame::z_up: the report's form, earth z up, reference (0, 0, +1).
/// - Magnetic reference (b_x, 0, b_z) from the current estimate (report, "Magnetic
///   distortion compensation"): the earth x axis points to horizontal magnetic north.
/// - Units: gyro [rad/s], dt [s]. Only the directions of accel and mag matter, so any
///   unit works (m/s^2, g, gauss, uT, raw counts).
///
/// Invariant: attitude() is always finite and unit (to rounding). Bad samples are
/// handled in-band: the affected correction is skipped or the step is held, and a
/// quadftc::Status bit says which.

#include <cmath>
#include <cstdint>
#include <limits>

#include "quadftc/params.hpp"
#include "quadftc/quaternion.hpp"
#include "quadftc/status.hpp"
#include "quadftc/types.hpp"

namespace quadftc {

/// Earth frame the filter's references are expressed in.
enum class EarthFrame : std::uint8_t {
  ned,   ///< north-east-down; body FRD; gravity reference (0, 0, -1)
  z_up,  ///< the report's z-up frame; gravity reference (0, 0, +1)
};

/// Fields of MadgwickParams, for MadgwickParams::validate().
enum class MadgwickField : std::uint8_t { none = 0, beta = 1u << 0, frame = 1u << 1, max_dt_s = 1u << 2 };
namespace detail {
template <>
struct is_field_set<MadgwickField> : std::true_type {};
}  // namespace detail

[[nodiscard]] constexpr const char* field_name(MadgwickField set) noexcept {
  switch (detail::lowest_field(set)) {
    case MadgwickField::beta: return "beta";
    case MadgwickField::frame: return "frame";
    case MadgwickField::max_dt_s: return "max_dt_s";
    default: return "none";
  }
}

/// Filter settings (plain aggregate).
template <typename Scalar>
struct MadgwickParams {
  /// Gradient-step gain beta [rad/s]: the rate at which the accel/mag correction turns the
  /// estimate (report §3.3). See beta_from_gyro_error(). 0 gives gyro-only integration.
  Scalar beta = Scalar(0.1);
  /// Earth frame of the references.
  EarthFrame frame = EarthFrame::ned;
  /// Longest accepted step [s]; a longer (or non-positive, non-finite) dt is rejected
  /// with Status::bad_dt, because the first-order integration is only good for short steps.
  Scalar max_dt_s = Scalar(0.1);

  /// beta finite and >= 0, frame one of the enumerators, max_dt_s finite and > 0.
  [[nodiscard]] constexpr MadgwickField validate() const noexcept {
    MadgwickField e = MadgwickField::none;
    e |= detail::flag_unless(detail::is_non_negative(beta), MadgwickField::beta);
    e |= detail::flag_unless(frame == EarthFrame::ned || frame == EarthFrame::z_up, MadgwickField::frame);
    e |= detail::flag_unless(detail::is_positive(max_dt_s), MadgwickField::max_dt_s);
    return e;
  }
};

/// beta = sqrt(3/4) * gyro_error: the report's gain choice (section "Filter gains"), from
/// the estimated mean gyro measurement error per axis [rad/s].
template <typename Scalar>
[[nodiscard]] constexpr Scalar beta_from_gyro_error(Scalar gyro_error_rad_s) noexcept {
  return static_cast<Scalar>(0.86602540378443864676L) * gyro_error_rad_s;  // sqrt(3) / 2
}

/// True when MadgwickParams::validate() finds no bad field.
template <typename Scalar>
[[nodiscard]] constexpr bool params_valid(const MadgwickParams<Scalar>& p) noexcept {
  return is_valid(p.validate());
}

/// Madgwick attitude filter. Fixed-size state (one quaternion and the settings), no heap.
///
/// Each update is: q <- normalise(q + dt (1/2 q (x) omega - beta g / |g|)), where g is the
/// gradient J^T f of the accel (and mag) alignment error f (report §3.2, §3.3). The error
/// functions are written in the report's unit-quaternion form, so the z-up MARG update
/// reproduces the report's reference implementation to rounding.
template <typename Scalar>
class Madgwick {
  static_assert(std::numeric_limits<Scalar>::is_iec559, "Madgwick needs an IEEE floating-point scalar");

 public:
  using Params = MadgwickParams<Scalar>;

  /// Default settings, attitude identity.
  Madgwick() noexcept : Madgwick(Params{}) {}

  /// Settings as given, attitude identity. Invalid settings (MadgwickParams::validate())
  /// are refused, never replaced (docs/design.md §10): the filter holds zeros instead
  /// (beta 0, max_dt_s 0), status() reports bad_params and every update and init_from_*
  /// returns bad_params and holds the state, until set_params() installs valid settings.
  explicit Madgwick(const Params& params) noexcept
      : params_(params_valid(params) ? params : refused_params()),
        status_(params_valid(params) ? Status::ok : Status::bad_params) {
    set_frame_sign();
  }

  /// Replace the settings. Invalid settings are refused: Status::bad_params, old kept.
  [[nodiscard]] Status set_params(const Params& params) noexcept {
    if (!params_valid(params)) return Status::bad_params;
    params_ = params;
    status_ = Status::ok;
    set_frame_sign();
    return Status::ok;
  }

  /// bad_params while the settings in place are invalid (the filter holds its state), ok
  /// otherwise.
  [[nodiscard]] Status status() const noexcept { return status_; }
  [[nodiscard]] const Params& params() const noexcept { return params_; }

  /// Current attitude estimate (body to earth), unit, finite.
  [[nodiscard]] const Quat<Scalar>& attitude() const noexcept { return q_; }

  /// Set the attitude. q is normalised; a zero-norm or non-finite q is replaced by the
  /// identity and reported as Status::bad_state.
  [[nodiscard]] Status reset(const Quat<Scalar>& q = Quat<Scalar>::Identity()) noexcept {
    const Scalar n = q.squaredNorm();
    if (!(n >= kMinNormSq && n <= kMaxNormSq)) {
      q_ = Quat<Scalar>::Identity();
      return Status::bad_state;
    }
    q_.coeffs() = q.coeffs() / std::sqrt(n);
    return Status::ok;
  }

  /// Turn the estimate by a rotation vector given in the body frame [rad]:
  /// q <- q (x) exp(rotation / 2) (quaternion.hpp's integrate_body_rate over a unit time).
  /// Used to add back the rotation a clipped gyro missed
  /// (GyroClipCompensator). A zero vector does nothing; a non-finite one is refused with
  /// Status::bad_state and the state kept.
  [[nodiscard]] Status rotate_body(const Vec3<Scalar>& rotation_rad) noexcept {
    const Scalar angle_sq = rotation_rad.squaredNorm();
    if (angle_sq == Scalar(0)) return Status::ok;
    if (!(angle_sq <= std::numeric_limits<Scalar>::max())) return Status::bad_state;
    q_ = integrate_body_rate<Scalar>(q_, rotation_rad, Scalar(1));
    return Status::ok;
  }

  /// 6-axis update from gyro [rad/s] and accelerometer over dt [s] (report §3.3, IMU).
  /// A bad accel skips the correction (Status::accel_rejected, gyro-only step); a
  /// non-finite gyro (gyro_rejected) or a bad dt (bad_dt) holds the state. A clipped gyro
  /// is integrated as read: see gyro_clip.hpp for the rotation it misses.
  [[nodiscard]] Status update_imu(const Vec3<Scalar>& gyro_rad_s, const Vec3<Scalar>& accel, Scalar dt_s) noexcept {
    return update<false>(gyro_rad_s, accel, accel, dt_s);
  }

  /// 9-axis update adding the magnetometer (report §3.3 and "Magnetic distortion
  /// compensation", MARG). A bad mag (zero, tiny, non-finite, or its earth-frame
  /// horizontal part below 0.001 of the field) falls back to update_imu and raises
  /// Status::mag_rejected. A bad accel skips both corrections:
  /// the magnetic reference needs the tilt the accel provides.
  [[nodiscard]] Status update_marg(const Vec3<Scalar>& gyro_rad_s, const Vec3<Scalar>& accel,
                                   const Vec3<Scalar>& mag, Scalar dt_s) noexcept {
    return update<true>(gyro_rad_s, accel, mag, dt_s);
  }

  /// Level the filter from one accelerometer sample at rest: roll and pitch from the
  /// sample, yaw (ZYX) zero. A bad sample leaves the state unchanged (accel_rejected).
  [[nodiscard]] Status init_from_accel(const Vec3<Scalar>& accel) noexcept {
    if (status_ != Status::ok) return status_;
    Quat<Scalar> level;
    if (!level_from_accel(accel, level)) return Status::accel_rejected;
    q_ = level;
    return Status::ok;
  }

  /// Level from the accelerometer and head from the magnetometer: the earth x axis on
  /// horizontal magnetic north (yaw = magnetic heading in NED). A bad mag levels only,
  /// with yaw zero (mag_rejected); a bad accel leaves the state unchanged (accel_rejected).
  [[nodiscard]] Status init_from_accel_mag(const Vec3<Scalar>& accel, const Vec3<Scalar>& mag) noexcept {
    if (status_ != Status::ok) return status_;
    Quat<Scalar> level;
    if (!level_from_accel(accel, level)) return Status::accel_rejected;
    q_ = level;
    const Scalar nm = mag.squaredNorm();
    if (!(nm >= kMinNormSq && nm <= kMaxNormSq)) return Status::mag_rejected;
    // Horizontal part of the levelled field; rotate it onto +x about the earth z axis.
    const Vec3<Scalar> h = level * (mag / std::sqrt(nm));
    const Scalar horizontal_sq = h.x() * h.x() + h.y() * h.y();
    if (!(horizontal_sq >= kMinHorizontalSq)) return Status::mag_rejected;
    Scalar c;
    Scalar s;
    half_angle(h.x(), -h.y(), c, s);  // yaw psi with cos psi ~ h_x, sin psi ~ -h_y
    q_ = Quat<Scalar>(c, Scalar(0), Scalar(0), s) * level;
    q_.normalize();
    return Status::ok;
  }

 private:
  // A sensor vector is usable when its squared norm is in [kMinNormSq, kMaxNormSq]:
  // this rejects zero, tiny (norm below 1e-6, no direction left) and non-finite samples
  // with two comparisons (NaN fails both).
  static constexpr Scalar kMinNormSq = Scalar(1e-12);
  static constexpr Scalar kMaxNormSq = std::numeric_limits<Scalar>::max();
  // Mag rejected when its earth-frame horizontal part is below 1e-3 of the field.
  static constexpr Scalar kMinHorizontalSq = Scalar(1e-6);

  // What a filter built from invalid settings holds: nothing integrates with these.
  static constexpr Params refused_params() noexcept {
    Params p{};
    p.beta = Scalar(0);
    p.max_dt_s = Scalar(0);
    return p;
  }

  void set_frame_sign() noexcept { gravity_sign_ = params_.frame == EarthFrame::ned ? Scalar(-1) : Scalar(1); }

  // (cos(a/2), sin(a/2)) up to a common sign, from (cos a, sin a) scaled by any rho > 0,
  // without trig: (rho + c, s) ~ (cos(a/2), sin(a/2)) for c >= 0, (s, rho - c) otherwise
  // (both are 2 rho cos(a/2) resp. 2 rho sin(a/2) times the answer, away from 0).
  static void half_angle(Scalar c, Scalar s, Scalar& half_c, Scalar& half_s) noexcept {
    const Scalar rho = std::sqrt(c * c + s * s);
    Scalar u = rho + c;
    Scalar v = s;
    if (c < Scalar(0)) {
      u = s;
      v = rho - c;
    }
    const Scalar n = u * u + v * v;
    if (!(n > std::numeric_limits<Scalar>::min())) {
      half_c = Scalar(1);
      half_s = Scalar(0);
      return;
    }
    const Scalar k = Scalar(1) / std::sqrt(n);
    half_c = k * u;
    half_s = k * v;
  }

  // q with zero yaw whose predicted gravity direction R(q)^T e3 equals the normalised,
  // frame-signed accel d: roll phi from (d_z, d_y), pitch theta from (rho, -d_x),
  // q = qy(theta) (x) qx(phi) (docs/design.md §2, ZYX).
  bool level_from_accel(const Vec3<Scalar>& accel, Quat<Scalar>& out) const noexcept {
    const Scalar na = accel.squaredNorm();
    if (!(na >= kMinNormSq && na <= kMaxNormSq)) return false;
    const Vec3<Scalar> d = accel * (gravity_sign_ / std::sqrt(na));
    const Scalar rho = std::sqrt(d.y() * d.y() + d.z() * d.z());
    Scalar cr;
    Scalar sr;
    half_angle(d.z(), d.y(), cr, sr);  // rho -> 0 (pitch +-90 deg) gives roll 0
    Scalar cp;
    Scalar sp;
    half_angle(rho, -d.x(), cp, sp);
    out = Quat<Scalar>(cp * cr, cp * sr, sp * cr, -sp * sr);  // qy(theta) (x) qx(phi)
    out.normalize();
    return true;
  }

  // One filter step. All of it is scalar code so that each product is formed once.
  template <bool kUseMag>
  // cppcheck-suppress unusedPrivateFunction ; called by update_imu and update_marg (template)
  Status update(const Vec3<Scalar>& gyro, const Vec3<Scalar>& accel, const Vec3<Scalar>& mag,
                Scalar dt) noexcept {
    // NaN fails too; refused settings hold max_dt_s = 0, so they always take this exit.
    if (!(dt > Scalar(0) && dt <= params_.max_dt_s)) return status_ != Status::ok ? status_ : Status::bad_dt;
    Status status = Status::ok;
    const Scalar w = q_.w(), x = q_.x(), y = q_.y(), z = q_.z();

    // Gyro increment dt/2 q (x) (0, omega) (eq. 9; report §3.1).
    const Scalar hx = Scalar(0.5) * dt * gyro.x();
    const Scalar hy = Scalar(0.5) * dt * gyro.y();
    const Scalar hz = Scalar(0.5) * dt * gyro.z();
    Scalar nw = w - (x * hx + y * hy + z * hz);
    Scalar nx = x + (w * hx + y * hz - z * hy);
    Scalar ny = y + (w * hy + z * hx - x * hz);
    Scalar nz = z + (w * hz + x * hy - y * hx);

    const Scalar na = accel.squaredNorm();
    if (na >= kMinNormSq && na <= kMaxNormSq) {
      // Normalised accel; in NED its sign is flipped, which turns the (0, 0, -1)
      // reference into the report's (0, 0, 1) form with the same gradient.
      const Scalar ka = gravity_sign_ / detail::sqrt_non_negative(na);  // na in range
      const Scalar x2 = x + x, y2 = y + y, z2 = z + z;
      // Third row of R(q) = R(q)^T e3, the predicted gravity direction in the body.
      const Scalar r31 = x2 * z - y2 * w;
      const Scalar r32 = y2 * z + x2 * w;
      const Scalar r33 = Scalar(1) - x2 * x - y2 * y;
      // e = f_g (+ b_z f_b), c = b_x f_b: the gradient below is J_g^T e + dR1/dq^T c.
      Scalar e1 = r31 - ka * accel.x();
      Scalar e2 = r32 - ka * accel.y();
      Scalar e3 = r33 - ka * accel.z();
      Scalar c1 = Scalar(0), c2 = Scalar(0), c3 = Scalar(0);
      bool use_mag = false;
      if constexpr (kUseMag) {
        const Scalar nm = mag.squaredNorm();
        if (nm >= kMinNormSq && nm <= kMaxNormSq) {
          const Scalar km = Scalar(1) / detail::sqrt_non_negative(nm);  // nm in range
          const Scalar mx = km * mag.x(), my = km * mag.y(), mz = km * mag.z();
          const Scalar r11 = Scalar(1) - y2 * y - z2 * z;
          const Scalar r12 = x2 * y - z2 * w;
          const Scalar r13 = x2 * z + y2 * w;
          const Scalar r21 = x2 * y + z2 * w;
          const Scalar r22 = Scalar(1) - x2 * x - z2 * z;
          const Scalar r23 = y2 * z - x2 * w;
          // Earth-frame field h = R(q) m; reference b = (|h_xy|, 0, h_z) (report,
          // "Magnetic distortion compensation").
          const Scalar ex = r11 * mx + r12 * my + r13 * mz;
          const Scalar ey = r21 * mx + r22 * my + r23 * mz;
          const Scalar bz = r31 * mx + r32 * my + r33 * mz;
          const Scalar horizontal_sq = ex * ex + ey * ey;
          if (horizontal_sq >= kMinHorizontalSq) {
            const Scalar bx = detail::sqrt_non_negative(horizontal_sq);  // >= kMinHorizontalSq
            // f_b = R(q)^T b - m = b_x R row 1 + b_z R row 3 - m.
            const Scalar f4 = bx * r11 + bz * r31 - mx;
            const Scalar f5 = bx * r12 + bz * r32 - my;
            const Scalar f6 = bx * r13 + bz * r33 - mz;
            e1 += bz * f4;
            e2 += bz * f5;
            e3 += bz * f6;
            c1 = bx * f4;
            c2 = bx * f5;
            c3 = bx * f6;
            use_mag = true;
          } else {
            status |= Status::mag_rejected;  // field (nearly) vertical: no heading in it
          }
        } else {
          status |= Status::mag_rejected;
        }
      }
      // Half the gradient J^T f (report §3.2): J_g^T e, plus the R row-1 terms with c.
      Scalar gw = x * e2 - y * e1;
      Scalar gx = z * e1 + w * e2 - x2 * e3;
      Scalar gy = z * e2 - w * e1 - y2 * e3;
      Scalar gz = x * e1 + y * e2;
      // cppcheck-suppress knownConditionTrueFalse ; set inside `if constexpr (kUseMag)` above
      if (use_mag) {
        gw += y * c3 - z * c2;
        gx += y * c2 + z * c3;
        gy += x * c2 + w * c3 - y2 * c1;
        gz += x * c3 - w * c2 - z2 * c1;
      }
      const Scalar ng = gw * gw + gx * gx + gy * gy + gz * gz;
      if (ng > std::numeric_limits<Scalar>::min()) {  // zero at the exact optimum
        const Scalar k = params_.beta * dt / detail::sqrt_non_negative(ng);  // ng > 0
        nw -= k * gw;
        nx -= k * gx;
        ny -= k * gy;
        nz -= k * gz;
      }
    } else {
      status |= Status::accel_rejected;
      if constexpr (kUseMag) {
        const Scalar nm = mag.squaredNorm();
        if (!(nm >= kMinNormSq && nm <= kMaxNormSq)) status |= Status::mag_rejected;
      }
    }

    // Normalise. Accel and mag enter normalised and beta, dt are bounded, so only the
    // gyro can make this non-finite (NaN/inf, or so large that dt * omega overflows).
    const Scalar nq = nw * nw + nx * nx + ny * ny + nz * nz;
    if (!(nq >= kMinNormSq && nq <= kMaxNormSq)) return status | Status::gyro_rejected;
    const Scalar kq = Scalar(1) / detail::sqrt_non_negative(nq);  // nq in range
    q_ = Quat<Scalar>(kq * nw, kq * nx, kq * ny, kq * nz);
    return status;
  }

  Params params_;
  Status status_ = Status::ok;
  Scalar gravity_sign_ = Scalar(-1);
  Quat<Scalar> q_ = Quat<Scalar>::Identity();
};

using Madgwickf = Madgwick<float>;
using Madgwickd = Madgwick<double>;
using MadgwickParamsf = MadgwickParams<float>;
using MadgwickParamsd = MadgwickParams<double>;

}  // namespace quadftc
