#pragma once
/// @file allocation.hpp
/// @brief Control allocation: solve B Omega_bar = w every step, then fit the rotor limits
/// with a stated axis priority (docs/design.md §7.1-7.2; docs/allocation.md gives the reasons).
///
/// Conventions (docs/design.md §2, §4):
/// - Wrench w = (U [N] along -z_B, tau_phi, tau_theta, tau_psi [N m]) in FRD.
/// - B is the 4 x 4 effectiveness of mixer.hpp (healthy M, or B(alpha, beta) of eq. 15,
///   or the estimate B_hat of eq. 28); Omega_bar_s is rotor s's squared speed in the unit of
///   rho and kappa (rpm^2 for the paper's presets).
/// - Row scales differ by orders of magnitude (rho ~ 5e-9, kappa ~ 5e-11), so every
///   singularity test is relative to the l1 norm of the row it concerns.
///
/// Invariants: every output is finite; Allocation::omega_sq is in [omega_sq_min,
/// omega_sq_max] for every input, including non-finite B or w.

#include <array>
#include <cmath>
#include <cstdint>
#include <limits>

#include <Eigen/LU>

#include "quadftc/detail/compiler.hpp"
#include "quadftc/params.hpp"
#include "quadftc/status.hpp"
#include "quadftc/types.hpp"

namespace quadftc {

/// Relative pivot threshold of solve_structured: pivot k must exceed this times the l1 norm
/// of row k of B. The + and X frames with alpha, beta in [0.1, 1] stay above 3.2e-2
/// (docs/allocation.md), so this only trips for a column scaled nearly to zero.
template <typename Scalar>
[[nodiscard]] constexpr Scalar default_pivot_threshold() noexcept {
  return Scalar(1e-3);
}

/// Relative determinant threshold of solve_generic: |det(D B)| with D = diag(1 / l1 row
/// norms) must exceed this (the + and X frames with alpha, beta in [0.1, 1] stay above 5.6e-3).
template <typename Scalar>
[[nodiscard]] constexpr Scalar default_determinant_threshold() noexcept {
  return Scalar(1e-5);
}

/// Result of a plain solve (no rotor limits).
template <typename Scalar>
struct SolveResult {
  Vec4<Scalar> omega_sq;  ///< B^-1 w, or the fallback of detail::fallback_directions; finite
  Status status;          ///< ok, or allocation_singular when the fallback was used
};

namespace detail {

/// l1 norm of each row of B (NaN or infinity propagates, so the pivot tests fail).
template <typename Scalar>
[[nodiscard]] inline Vec4<Scalar> row_l1(const Mat4<Scalar>& b) noexcept {
  return b.cwiseAbs().rowwise().sum();
}

/// Fixed-order LU factors (Doolittle, no pivot search) with one reciprocal per pivot.
template <typename Scalar>
struct StructuredLu {
  Mat4<Scalar> lu;            ///< strictly lower part: multipliers; upper part: U
  Vec4<Scalar> inv_pivot;     ///< 1 / U(k, k), or 0 where the pivot failed
  Vec4<Scalar> row_l1;        ///< l1 norm of each row of B (what the pivot tests scale by)
  bool regular;               ///< every pivot above threshold times its row's l1 norm
};

/// Eliminate in the fixed order thrust, roll, pitch, yaw (rows) against rotors 1..4
/// (columns). The thrust row has only positive entries, so pivot 1 is alpha_1 rho > 0;
/// pivots 2 and 3 depend only on geometry and alpha (nonzero when rotors 1 and 2 differ in
/// y and rotors 1-3 are not collinear: true for the + and X frames); the yaw row comes last,
/// so pivot 4 = det(B) / (p1 p2 p3) is nonzero exactly when B is invertible.
template <typename Scalar>
[[nodiscard]] inline StructuredLu<Scalar> factor_structured(const Mat4<Scalar>& b, Scalar threshold) noexcept {
  StructuredLu<Scalar> f{b, Vec4<Scalar>::Zero(), row_l1(b), true};
  const Vec4<Scalar> scale = threshold * f.row_l1;
  // cppcheck-suppress constVariable ; Eigen is not on cppcheck's path: a(i, j) -= ... writes
  Mat4<Scalar>& a = f.lu;
  QUADFTC_UNROLL4
  for (int k = 0; k < 4; ++k) {
    const Scalar pivot = a(k, k);
    const bool ok = std::abs(pivot) > scale(k);  // false for NaN
    f.regular = f.regular && ok;
    const Scalar inv = Scalar(1) / (ok ? pivot : Scalar(1));
    f.inv_pivot(k) = ok ? inv : Scalar(0);
    QUADFTC_UNROLL4
    for (int i = k + 1; i < 4; ++i) {
      const Scalar m = a(i, k) * f.inv_pivot(k);
      a(i, k) = m;
      QUADFTC_UNROLL4
      for (int j = k + 1; j < 4; ++j) a(i, j) -= m * a(k, j);
    }
  }
  return f;
}

/// Forward and back substitution with the factors of factor_structured.
template <typename Scalar>
[[nodiscard]] inline Vec4<Scalar> substitute(const StructuredLu<Scalar>& f, const Vec4<Scalar>& rhs) noexcept {
  const Mat4<Scalar>& a = f.lu;
  Vec4<Scalar> y = rhs;
  QUADFTC_UNROLL4
  for (int i = 1; i < 4; ++i) {
    QUADFTC_UNROLL4
    for (int j = 0; j < i; ++j) y(i) -= a(i, j) * y(j);
  }
  Vec4<Scalar> x;
  QUADFTC_UNROLL4
  for (int i = 3; i >= 0; --i) {
    Scalar s = y(i);
    QUADFTC_UNROLL4
    for (int j = i + 1; j < 4; ++j) s -= a(i, j) * x(j);
    x(i) = s * f.inv_pivot(i);
  }
  return x;
}

/// B with every non-finite entry replaced by 0.
template <typename Scalar>
[[nodiscard]] inline Mat4<Scalar> sanitized(const Mat4<Scalar>& b) noexcept {
  return b.unaryExpr([](Scalar v) { return std::isfinite(v) ? v : Scalar(0); });
}

/// Fallback per-axis directions for a singular or non-finite B (columns: per unit U,
/// tau_phi, tau_theta, tau_psi). Yaw is given up (last column 0), and thrust, roll and pitch
/// use the damped minimum-norm solution of the row-normalised top three rows,
/// X = A^T (A A^T + lambda I)^-1, A = D B_top, D = diag(1 / l1 row norm), lambda = 1e-4,
/// refined once (below), P = X D.
/// A lost rotor gets 0 (its column is zero), so the remaining three hold thrust and
/// attitude where that is possible: the usual "give up yaw" strategy after a rotor loss.
template <typename Scalar>
[[nodiscard]] inline Mat4<Scalar> fallback_directions(const Mat4<Scalar>& b_raw) noexcept {
  const Mat4<Scalar> b = sanitized(b_raw);
  const Vec4<Scalar> norm = row_l1(b);
  Vec3<Scalar> d;
  for (int i = 0; i < 3; ++i) {
    const bool usable = norm(i) > std::numeric_limits<Scalar>::min() && std::isfinite(norm(i));
    const Scalar divisor = usable ? norm(i) : Scalar(1);  // never divide by 0 or NaN
    d(i) = usable ? Scalar(1) / divisor : Scalar(0);
  }
  const Eigen::Matrix<Scalar, 3, 4> a = d.asDiagonal() * b.template topRows<3>();
  const Mat3<Scalar> gram = a * a.transpose() + Scalar(1e-4) * Mat3<Scalar>::Identity();
  // One step of iterated Tikhonov, X (2 I - A X), squares the damping bias lambda / s^2
  // where A has full row rank and leaves exactly dependent directions at zero.
  const Eigen::Matrix<Scalar, 4, 3> x = a.transpose() * gram.inverse();
  const Eigen::Matrix<Scalar, 4, 3> refined = x * (Scalar(2) * Mat3<Scalar>::Identity() - a * x);
  Mat4<Scalar> p = Mat4<Scalar>::Zero();
  p.template leftCols<3>() = refined * d.asDiagonal();
  if (!all_finite(p)) p.setZero();
  return p;
}

}  // namespace detail

/// Solve B Omega_bar = w by fixed-order elimination (one reciprocal per pivot, no pivot
/// search, no generic inverse). A pivot at or below threshold * (l1 norm of its row), or a
/// non-finite result, gives the fallback of detail::fallback_directions and
/// Status::allocation_singular. The result is not limited to the rotor range.
/// @note Eqs. (15) and (28) of the paper; docs/allocation.md.
template <typename Scalar>
[[nodiscard]] inline SolveResult<Scalar> solve_structured(
    const Mat4<Scalar>& b, const Vec4<Scalar>& w,
    Scalar threshold = default_pivot_threshold<Scalar>()) noexcept {
  const detail::StructuredLu<Scalar> f = detail::factor_structured(b, threshold);
  const Vec4<Scalar> x = detail::substitute(f, w);
  if (f.regular && all_finite(x)) return {x, Status::ok};
  const Vec4<Scalar> fallback = detail::fallback_directions(b) * w;
  return {all_finite(fallback) ? fallback : Vec4<Scalar>::Zero(), Status::allocation_singular};
}

/// Solve B Omega_bar = w with Eigen's fixed-size 4 x 4 inverse of the row-normalised
/// matrix D B (D = diag(1 / l1 row norms), which keeps det away from float underflow:
/// the paper's rows span rho ~ 5e-9 to kappa ~ 5e-11). |det(D B)| at or below threshold,
/// or a non-finite result, gives the same fallback and flag as solve_structured.
template <typename Scalar>
[[nodiscard]] inline SolveResult<Scalar> solve_generic(
    const Mat4<Scalar>& b, const Vec4<Scalar>& w,
    Scalar threshold = default_determinant_threshold<Scalar>()) noexcept {
  const Vec4<Scalar> d = detail::row_l1(b).cwiseInverse();
  const Mat4<Scalar> a = d.asDiagonal() * b;
  Mat4<Scalar> inv = Mat4<Scalar>::Zero();
  Scalar det = Scalar(0);
  bool invertible = false;
  a.computeInverseAndDetWithCheck(inv, det, invertible, Scalar(0));
  const Vec4<Scalar> x = inv * d.cwiseProduct(w);
  if (std::abs(det) > threshold && all_finite(x)) return {x, Status::ok};
  const Vec4<Scalar> fallback = detail::fallback_directions(b) * w;
  return {all_finite(fallback) ? fallback : Vec4<Scalar>::Zero(), Status::allocation_singular};
}

/// Threshold of solve_rank_one: every alpha_s must exceed it, and so must the magnitude of
/// the Sherman-Morrison denominator 1 + q^T M^-1 e4 (dimensionless, docs/allocation.md
/// "Rank-one solve"). For the + and X frames the denominator is (1/4) sum_s beta_s / alpha_s,
/// at least 0.1 for alpha, beta in [0.1, 1], so this only trips for a column scaled nearly
/// to zero or a mixer whose yaw row cancels its thrust-torque part; the LU path then decides.
template <typename Scalar>
[[nodiscard]] constexpr Scalar default_rank_one_threshold() noexcept {
  return Scalar(1e-3);
}

/// M^-1 of a healthy mixer, computed once (construction, not the 1 kHz step), with the yaw
/// row M2 of M that the rank-one update of eq. (15) needs.
template <typename Scalar>
struct MixerInverse {
  Mat4<Scalar> inverse;   ///< M^-1; zero when M is not invertible (rank_one_pieces relies on it)
  Vec4<Scalar> yaw_row;   ///< M2 = row 4 of M
  bool regular = false;   ///< |det(D M)| above default_determinant_threshold (D: 1 / row l1 norms)

  MixerInverse() noexcept : inverse(Mat4<Scalar>::Zero()), yaw_row(Vec4<Scalar>::Zero()) {}
  /// Inverts D M (rows scaled by their l1 norms, as solve_generic does) and undoes D.
  explicit MixerInverse(const Mat4<Scalar>& m) noexcept : inverse(Mat4<Scalar>::Zero()), yaw_row(m.row(3).transpose()) {
    const Vec4<Scalar> l1 = m.cwiseAbs().rowwise().sum();
    bool usable = all_finite(m);
    for (int i = 0; i < 4; ++i) usable = usable && l1(i) > std::numeric_limits<Scalar>::min();
    if (!usable) return;
    const Vec4<Scalar> d = l1.cwiseInverse();
    Mat4<Scalar> inv = Mat4<Scalar>::Zero();
    Scalar det = Scalar(0);
    bool invertible = false;
    (d.asDiagonal() * m).eval().computeInverseAndDetWithCheck(inv, det, invertible, Scalar(0));
    regular = invertible && std::abs(det) > default_determinant_threshold<Scalar>() && all_finite(inv);
    if (regular) inverse = inv * d.asDiagonal();
  }
};

namespace detail {

/// The per-(alpha, beta) pieces of B(alpha, beta)^-1 by Sherman-Morrison. With
/// A = M diag(alpha), u = e4 and v = M2 o (beta - alpha), B = A + u v^T (eq. 15) and
///   B^-1 w = A^-1 w - A^-1 e4 (v^T A^-1 w) / (1 + v^T A^-1 e4),
/// A^-1 = diag(1 / alpha) M^-1. Writing g = M^-1 w, q_s = M2_s (beta_s - alpha_s) / alpha_s
/// and c = M^-1 e4: B^-1 w = diag(1 / alpha) (g - c (q^T g) / (1 + q^T c)). Since M2 is
/// row 4 of M, M2^T M^-1 = e4^T: with p_s = M2_s beta_s / alpha_s (q = p - M2),
/// q^T g = p^T g - w_4 and 1 + q^T c = p^T c. docs/allocation.md "Rank-one solve".
template <typename Scalar>
struct RankOnePieces {
  Vec4<Scalar> inv_alpha;  ///< 1 / alpha_s
  Vec4<Scalar> p;          ///< M2_s beta_s / alpha_s
  Scalar inv_denom = Scalar(0);  ///< 1 / (p^T c) = 1 / (1 + q^T c)
  bool regular = false;            ///< M regular, every alpha_s and |1 + q^T c| above the threshold;
                           ///< the other members are meaningful only when true
};

/// Smallest entry (detail::min_of: VMINNM on FPv5, selects elsewhere); NaN entries make it
/// NaN or are skipped, so callers test `min4(x) > t`, which a NaN entry can only fail
/// through the finiteness test of the result.
template <typename Scalar>
[[nodiscard]] inline Scalar min4(const Vec4<Scalar>& x) noexcept {
  return min_of(min_of(x(0), x(1)), min_of(x(2), x(3)));
}
/// Largest entry (detail::max_of), with the NaN behaviour of min4.
template <typename Scalar>
[[nodiscard]] inline Scalar max4(const Vec4<Scalar>& x) noexcept {
  return max_of(max_of(x(0), x(1)), max_of(x(2), x(3)));
}

template <typename Scalar>
[[nodiscard]] inline RankOnePieces<Scalar> rank_one_pieces(const MixerInverse<Scalar>& m, const Vec4<Scalar>& alpha,
                                                           const Vec4<Scalar>& beta, Scalar threshold) noexcept {
  RankOnePieces<Scalar> pieces;
  // A NaN alpha_s passes the min test when another entry is smaller (x < NaN is false), so
  // the reciprocals below become NaN and the caller's finiteness test of the solution fails.
  // M not regular needs no test of its own: its inverse is zero, so is p^T c below.
  pieces.regular = min4(alpha) > threshold;
  if (!pieces.regular) return pieces;
  QUADFTC_UNROLL4
  for (int s = 0; s < 4; ++s) {
    pieces.inv_alpha(s) = Scalar(1) / alpha(s);
    pieces.p(s) = m.yaw_row(s) * beta(s) * pieces.inv_alpha(s);
  }
  const Vec4<Scalar>& p = pieces.p;
  const Scalar denom = p(0) * m.inverse(0, 3) + p(1) * m.inverse(1, 3) + p(2) * m.inverse(2, 3) + p(3) * m.inverse(3, 3);
  pieces.regular = std::abs(denom) > threshold;  // false for NaN (a non-finite beta)
  if (!pieces.regular) return pieces;
  pieces.inv_denom = Scalar(1) / denom;
  return pieces;
}

/// B^-1 rhs with the pieces of rank_one_pieces (29 multiply-adds).
template <typename Scalar>
[[nodiscard]] inline Vec4<Scalar> apply_rank_one(const MixerInverse<Scalar>& m, const RankOnePieces<Scalar>& pieces,
                                                 const Vec4<Scalar>& rhs) noexcept {
  Vec4<Scalar> g;
  QUADFTC_UNROLL4
  for (int i = 0; i < 4; ++i) {
    g(i) = m.inverse(i, 0) * rhs(0) + m.inverse(i, 1) * rhs(1) + m.inverse(i, 2) * rhs(2) + m.inverse(i, 3) * rhs(3);
  }
  const Vec4<Scalar>& p = pieces.p;
  const Scalar kg = (p(0) * g(0) - rhs(3) + p(1) * g(1) + p(2) * g(2) + p(3) * g(3)) * pieces.inv_denom;
  Vec4<Scalar> x;
  QUADFTC_UNROLL4
  for (int i = 0; i < 4; ++i) x(i) = (g(i) - m.inverse(i, 3) * kg) * pieces.inv_alpha(i);
  return x;
}

}  // namespace detail

/// The LU path of solve_rank_one, out of line.
template <typename Scalar>
QUADFTC_COLD SolveResult<Scalar> solve_rank_one_fallback(const Mat4<Scalar>& b, const Vec4<Scalar>& w) noexcept {
  return solve_structured<Scalar>(b, w);
}

/// Solve B(alpha, beta) Omega_bar = w with B = M diag(alpha) + e4 (M2 o (beta - alpha))^T
/// (eq. 15) by the Sherman-Morrison formula on the precomputed M^-1: 5 divisions and about
/// 50 multiply-adds, for any invertible M ("+", "X" or another frame). b must be
/// B(alpha, beta) of the M that m inverts (faulted_effectiveness, or AdaptiveFtc's B_hat); it
/// is used only on the LU path: when an alpha_s or the denominator is at or below threshold
/// (default_rank_one_threshold), M was not invertible, or the result is not finite, the
/// answer is solve_structured(b, w) (LU, then its own fallback). The result is not limited
/// to the rotor range.
/// @note Eqs. (15) and (28) of the paper; docs/allocation.md "Rank-one solve".
template <typename Scalar>
[[nodiscard]] inline SolveResult<Scalar> solve_rank_one(
    const Mat4<Scalar>& b, const MixerInverse<Scalar>& m, const Vec4<Scalar>& alpha, const Vec4<Scalar>& beta,
    const Vec4<Scalar>& w, Scalar threshold = default_rank_one_threshold<Scalar>()) noexcept {
  const detail::RankOnePieces<Scalar> p = detail::rank_one_pieces(m, alpha, beta, threshold);
  // One result object for both paths: the fast path writes it once, the LU path overwrites it
  // (no copy between two return slots).
  SolveResult<Scalar> r{Vec4<Scalar>::Zero(), Status::ok};
  if (p.regular) {
    r.omega_sq = detail::apply_rank_one(m, p, w);
    if (detail::all_finite_sum(r.omega_sq)) return r;
  }
  r = solve_rank_one_fallback(b, w);
  return r;
}

/// Which demand gives way first when the rotor limits cannot meet all of w.
enum class AxisPriority : std::uint8_t {
  /// Default (PX4 sequential desaturation, ArduPilot): keep roll/pitch, shift collective
  /// thrust to fit them; where the zero-yaw-torque collective falls short, trade yaw torque
  /// for thrust; then the yaw torque closest to the demand that keeps that thrust.
  roll_pitch_thrust_yaw,
  /// Keep roll/pitch, then yaw, shifting collective thrust for both.
  roll_pitch_yaw_thrust,
  /// Keep collective thrust (at zero roll/pitch torque, trading yaw torque for it where the
  /// zero-yaw collective falls short), then fit as much roll/pitch, then yaw, as the
  /// remaining margin allows.
  thrust_roll_pitch_yaw,
};

/// Rotor limits and priority. Squared speeds in the unit of rho and kappa.
template <typename Scalar>
struct AllocatorParams {
  Scalar omega_sq_min;    ///< lowest squared rotor speed, >= 0 (e.g. idle speed squared)
  Scalar omega_sq_max;    ///< highest squared rotor speed, > omega_sq_min
  AxisPriority priority = AxisPriority::roll_pitch_thrust_yaw;  ///< what gives way first
  /// Thrust-over-yaw priorities only: when the collective does not fit at zero yaw torque,
  /// trade yaw torque for thrust (docs/allocation.md "Yaw traded for thrust"). On by
  /// default; a call can suspend it (YawTrade), as AttitudeLoop does while the gyro clips.
  bool trade_yaw_for_thrust = true;
};

/// Whether one allocate() call may trade yaw torque for thrust. `suspended` keeps the
/// collective on the zero-yaw-torque direction for that call whatever
/// AllocatorParams::trade_yaw_for_thrust says; AttitudeLoop suspends the trade while a gyro
/// axis is clipped (docs/allocation.md "Yaw traded for thrust").
enum class YawTrade : std::uint8_t {
  as_configured,  ///< AllocatorParams::trade_yaw_for_thrust decides
  suspended,      ///< no trade in this call
};

/// Fields of AllocatorParams, as bits of what validate() returns.
enum class AllocatorParamsField : std::uint8_t {
  omega_sq_min = 1u << 0,  ///< non-finite or negative
  omega_sq_max = 1u << 1,  ///< non-finite or not above omega_sq_min
  priority = 1u << 2,      ///< not an AxisPriority value
};

/// The wrong fields of p as a bitmask of AllocatorParamsField (0: valid). An Allocator built
/// from invalid parameters reports Status::bad_params on every allocate().
template <typename Scalar>
[[nodiscard]] inline std::uint8_t validate(const AllocatorParams<Scalar>& p) noexcept {
  unsigned bad = 0u;
  const bool lo_ok = std::isfinite(p.omega_sq_min) && p.omega_sq_min >= Scalar(0);
  if (!lo_ok) bad |= static_cast<unsigned>(AllocatorParamsField::omega_sq_min);
  if (!(std::isfinite(p.omega_sq_max) && p.omega_sq_max > (lo_ok ? p.omega_sq_min : Scalar(0)))) {
    bad |= static_cast<unsigned>(AllocatorParamsField::omega_sq_max);
  }
  if (static_cast<std::uint8_t>(p.priority) > static_cast<std::uint8_t>(AxisPriority::thrust_roll_pitch_yaw)) {
    bad |= static_cast<unsigned>(AllocatorParamsField::priority);
  }
  return static_cast<std::uint8_t>(bad);
}

/// The rotor speed range of a vehicle as squared-speed limits.
template <typename Scalar>
[[nodiscard]] constexpr AllocatorParams<Scalar> allocator_params(
    const VehicleParams<Scalar>& vehicle,
    AxisPriority priority = AxisPriority::roll_pitch_thrust_yaw) noexcept {
  return AllocatorParams<Scalar>{vehicle.rotor_speed_min * vehicle.rotor_speed_min,
                                 vehicle.rotor_speed_max * vehicle.rotor_speed_max, priority};
}

/// Output of Allocator::allocate. Every member is finite.
template <typename Scalar>
struct Allocation {
  Vec4<Scalar> omega_sq;     ///< applied squared speeds, in [omega_sq_min, omega_sq_max]
  Vec4<Scalar> unallocated;  ///< w - B omega_sq (w with non-finite entries replaced by 0;
                             ///< an entry that overflows the scalar reports the whole demand)
  std::uint8_t saturated = 0u;   ///< bit s: rotor s at a limit while the demand was being fitted
  Status status = Status::ok;
};

namespace detail {

/// The per-axis direction pieces of one allocation: Omega_bar = thrust_dir U + roll_pitch
/// + yaw, plus which rotors a collective shift moves.
template <typename Scalar>
struct AxisSplit {
  Vec4<Scalar> thrust_dir;   ///< P e_1: squared speeds per newton of U, zero torque
  Vec4<Scalar> roll_pitch;   ///< P (0, tau_phi, tau_theta, 0)
  Vec4<Scalar> yaw_dir;      ///< P e_4: squared speeds per N m of tau_psi (0 when yaw is given up)
  Vec4<Scalar> yaw;          ///< tau_psi yaw_dir
  Vec4<Scalar> inv_thrust;   ///< 1 / thrust_dir_s for rotors the shift moves, else 0
  Vec4<Scalar> inv_yaw;      ///< 1 / yaw_dir_s for rotors a yaw shift moves, else 0
};

/// 1 / dir_s where |dir_s| is above 1e-4 max_s |dir_s|, else 0 (a rotor the shift along dir
/// does not move).
template <typename Scalar>
[[nodiscard]] inline Vec4<Scalar> shift_reciprocals(const Vec4<Scalar>& dir) noexcept {
  const Scalar d_max = dir.cwiseAbs().maxCoeff();
  Vec4<Scalar> inv;
  for (int i = 0; i < 4; ++i) {
    const Scalar d = dir(i);
    const bool moved = std::abs(d) > Scalar(1e-4) * d_max;
    const Scalar divisor = moved ? d : Scalar(1);  // never divide by a vanishing entry
    inv(i) = moved ? Scalar(1) / divisor : Scalar(0);
  }
  return inv;
}

/// Per-rotor bounds on a collective shift k: lo <= base_s + gain dir_s + k t_s <= hi gives
/// k in [lower_s(gain), upper_s(gain)], each affine in gain: value = c - gain * slope.
template <typename Scalar>
struct ShiftBounds {
  Vec4<Scalar> lower_c, upper_c, slope;
};

template <typename Scalar>
[[nodiscard]] inline ShiftBounds<Scalar> shift_bounds(const Vec4<Scalar>& base, const Vec4<Scalar>& dir,
                                                      const Vec4<Scalar>& inv_t, Scalar lo,
                                                      Scalar hi) noexcept {
  ShiftBounds<Scalar> s;
  for (int i = 0; i < 4; ++i) {
    const bool up = inv_t(i) > Scalar(0);  // shift raises this rotor
    s.lower_c(i) = ((up ? lo : hi) - base(i)) * inv_t(i);
    s.upper_c(i) = ((up ? hi : lo) - base(i)) * inv_t(i);
    s.slope(i) = dir(i) * inv_t(i);
  }
  return s;
}

/// Largest gain in [0, 1] such that lo <= base + gain dir + k t <= hi for some k (k = 0 for
/// rotors the shift does not move; pass inv_t = 0 everywhere to forbid the shift).
/// Pairwise: the k-intervals of rotors i and j intersect iff
/// gain (slope_j - slope_i) <= upper_c_j - lower_c_i and the same with i and j swapped. Of the
/// two, only the one whose slope difference is positive bounds the gain (the other holds for
/// every gain >= 0 once the base fits), so each unordered pair is one test and at most one
/// division: 6 instead of the 12 ordered pairs, with the same limits (s_i - s_j is exactly
/// -(s_j - s_i)) and so the same result.
template <typename Scalar>
[[nodiscard]] inline Scalar max_gain(const Vec4<Scalar>& base, const Vec4<Scalar>& dir, const Vec4<Scalar>& inv_t,
                                     Scalar lo, Scalar hi) noexcept {
  const ShiftBounds<Scalar> s = shift_bounds(base, dir, inv_t, lo, hi);
  const Scalar tol = Scalar(64) * std::numeric_limits<Scalar>::epsilon();
  Scalar gain = Scalar(1);
  for (int i = 0; i < 4; ++i) {
    if (inv_t(i) != Scalar(0)) continue;
    // Not moved by the shift: lo <= base + gain dir <= hi on its own.
    const Scalar room = dir(i) > Scalar(0) ? hi - base(i) : lo - base(i);
    const Scalar limit = dir(i) != Scalar(0) ? room / dir(i) : Scalar(1);
    gain = limit < gain ? limit : gain;
  }
  for (int i = 0; i < 3; ++i) {
    for (int j = i + 1; j < 4; ++j) {
      if (inv_t(i) == Scalar(0) || inv_t(j) == Scalar(0)) continue;
      const Scalar d = s.slope(j) - s.slope(i);
      // d > 0: the pair (i, j) bounds the gain, else (j, i), whose slope difference is -d.
      const Scalar rhs = d > Scalar(0) ? s.upper_c(j) - s.lower_c(i) : s.upper_c(i) - s.lower_c(j);
      const Scalar coef = std::abs(d);
      // coef <= 0 (both orders): no upper bound on the gain (only a lower one when the base
      // itself is infeasible, which the final clip handles). Ignoring it keeps the result
      // continuous where rounding makes rhs ~ 0 after a previous stage's fit. A coef at
      // rounding level (the direction does not change this pair's spread) is 0, or
      // rhs / coef would be rounding over rounding.
      const Scalar coef_tol = tol * (std::abs(s.slope(i)) + std::abs(s.slope(j)));
      const Scalar limit = coef > coef_tol ? rhs / coef : Scalar(1);
      gain = limit < gain ? limit : gain;
    }
  }
  return clamp(gain, Scalar(0), Scalar(1));  // NaN -> 0
}

/// Collective shift k closest to 0 with lo <= base + k t <= hi; the midpoint of the bounds
/// when no k fits (spreads the violation, the final clip removes it).
template <typename Scalar>
[[nodiscard]] inline Scalar best_shift(const Vec4<Scalar>& base, const Vec4<Scalar>& inv_t, Scalar lo,
                                       Scalar hi) noexcept {
  const ShiftBounds<Scalar> s = shift_bounds(base, Vec4<Scalar>::Zero().eval(), inv_t, lo, hi);
  Scalar k_lo = std::numeric_limits<Scalar>::lowest();
  Scalar k_hi = std::numeric_limits<Scalar>::max();
  for (int i = 0; i < 4; ++i) {
    if (inv_t(i) == Scalar(0)) continue;
    k_lo = s.lower_c(i) > k_lo ? s.lower_c(i) : k_lo;
    k_hi = s.upper_c(i) < k_hi ? s.upper_c(i) : k_hi;
  }
  if (k_lo > k_hi) return Scalar(0.5) * k_lo + Scalar(0.5) * k_hi;
  return clamp(Scalar(0), k_lo, k_hi);
}

}  // namespace detail

/// Saturation-aware allocation: solve B Omega_bar = w (solve_structured's factors); when
/// that solution leaves the rotor range, split it into per-axis directions P = B^-1 (so a
/// faulted B keeps its meaning) and fit [omega_sq_min, omega_sq_max] by the configured
/// AxisPriority. Stateless; bounded
/// run time (fixed 4 x 4 loops); no heap.
/// @note Eqs. (15) and (28) of the paper; docs/design.md §7.1-7.2; docs/allocation.md.
template <typename Scalar>
class Allocator {
 public:
  /// Invalid parameters (AllocatorParams::validate(): non-finite, min < 0, max <= min,
  /// unknown priority) are refused, never replaced: status() reports bad_params and every
  /// allocate() returns zero squared speeds (no thrust), the whole demand unallocated and
  /// bad_params (docs/design.md §10). AttitudeLoop built with it commands the rotor minimum.
  explicit Allocator(const AllocatorParams<Scalar>& params) noexcept
      : params_(params), params_ok_(validate(params) == 0u) {}

  /// bad_params when the parameters were refused.
  [[nodiscard]] Status status() const noexcept { return params_ok_ ? Status::ok : Status::bad_params; }

  /// The limits and priority in use (after the constructor's checks).
  [[nodiscard]] const AllocatorParams<Scalar>& params() const noexcept { return params_; }

  /// Allocate the wrench demand w = (U, tau_phi, tau_theta, tau_psi) with effectiveness B.
  /// Status bits: allocation_singular (fallback directions used), bad_demand (non-finite
  /// entries of w replaced by 0), rotor_saturated (the exact solution left the range),
  /// thrust_reduced / roll_pitch_reduced / yaw_reduced (that part of w is in unallocated
  /// beyond rounding), bad_params (see the constructor). yaw_trade: see YawTrade.
  [[nodiscard]] Allocation<Scalar> allocate(const Mat4<Scalar>& b, const Vec4<Scalar>& w,
                                            YawTrade yaw_trade = YawTrade::as_configured) const noexcept {
    if (!params_ok_) return refused(w);
    Status status = Status::ok;
    const Vec4<Scalar> demand = finite_demand(w, status);
    const detail::StructuredLu<Scalar> f = detail::factor_structured(b, default_pivot_threshold<Scalar>());
    const bool trade = trades(yaw_trade);
    if (!f.regular) return allocate_singular(b, demand, trade, status);
    // A regular B is finite (a NaN or infinite entry fails a pivot test), so its row norms
    // are the factor's.
    const auto solve = [&f](const Vec4<Scalar>& rhs) { return detail::substitute(f, rhs); };
    return allocate_with(solve, true, b, f.row_l1, demand, trade, status);
  }

  /// The same allocation for B(alpha, beta) of eq. (15) with its fault factors, solved by
  /// the rank-one update of the precomputed M^-1 (solve_rank_one). b must be B(alpha, beta)
  /// of the M that m inverts (it gives the row norms and unallocated, and the LU path);
  /// alpha_s or the Sherman-Morrison denominator at or below default_rank_one_threshold
  /// gives allocate(b, w). Same output and status bits as allocate(b, w).
  /// @note Eq. (15) of the paper; docs/allocation.md "Rank-one solve".
  [[nodiscard]] Allocation<Scalar> allocate(const Mat4<Scalar>& b, const MixerInverse<Scalar>& m,
                                            const Vec4<Scalar>& alpha, const Vec4<Scalar>& beta,
                                            const Vec4<Scalar>& w,
                                            YawTrade yaw_trade = YawTrade::as_configured) const noexcept {
    const detail::RankOnePieces<Scalar> p =
        detail::rank_one_pieces(m, alpha, beta, default_rank_one_threshold<Scalar>());
    if (!params_ok_) return refused(w);
    if (!p.regular) return allocate_lu(b, w, yaw_trade);
    Status status = Status::ok;
    const Vec4<Scalar> demand = finite_demand(w, status);
    const auto solve = [&m, &p](const Vec4<Scalar>& rhs) { return detail::apply_rank_one(m, p, rhs); };
    return allocate_with(solve, true, b, detail::row_l1(b), demand, trades(yaw_trade), status);
  }

 private:
  /// Whether this call trades yaw torque for thrust.
  [[nodiscard]] bool trades(YawTrade yaw_trade) const noexcept {
    return params_.trade_yaw_for_thrust && yaw_trade == YawTrade::as_configured;
  }

  /// w with every non-finite entry replaced by 0 (Status::bad_demand).
  [[nodiscard]] static Vec4<Scalar> finite_demand(const Vec4<Scalar>& w, Status& status) noexcept {
    if (detail::all_finite_sum(w)) return w;  // the common case, one test
    return finite_demand_replaced(w, status);
  }
  [[nodiscard]] QUADFTC_COLD static Vec4<Scalar> finite_demand_replaced(const Vec4<Scalar>& w,
                                                                       Status& status) noexcept {
    Vec4<Scalar> demand;
    for (int i = 0; i < 4; ++i) {
      const bool finite = std::isfinite(w(i));
      demand(i) = finite ? w(i) : Scalar(0);
      if (!finite) status |= Status::bad_demand;
    }
    return demand;
  }

  /// Tolerance of the range tests: rounding of a squared speed near the ceiling.
  [[nodiscard]] Scalar speed_tolerance() const noexcept {
    const Scalar hi = params_.omega_sq_max;
    return Scalar(64) * std::numeric_limits<Scalar>::epsilon() * (hi > Scalar(1) ? hi : Scalar(1));
  }

  /// Every entry of x in [lo, hi] up to speed_tolerance (NaN: false). Without a branch per
  /// entry: the smallest and largest entries (VMINNM/VMAXNM on FPv5, which skip a NaN) against
  /// the bounds, and all_finite_sum for a NaN entry.
  [[nodiscard]] bool in_range(const Vec4<Scalar>& x) const noexcept {
    const Scalar tol = speed_tolerance();
    const bool above = detail::min4(x) >= params_.omega_sq_min - tol;
    const bool below = detail::max4(x) <= params_.omega_sq_max + tol;
    return static_cast<bool>(static_cast<unsigned>(above) & static_cast<unsigned>(below) &
                             static_cast<unsigned>(detail::all_finite_sum(x)));
  }

  /// The LU path of the rank-one allocate, out of line.
  [[nodiscard]] QUADFTC_COLD Allocation<Scalar> allocate_lu(const Mat4<Scalar>& b, const Vec4<Scalar>& w,
                                                        YawTrade yaw_trade) const noexcept {
    return allocate(b, w, yaw_trade);
  }

  /// Singular or non-finite B: the fallback directions of the sanitised B, out of line.
  [[nodiscard]] QUADFTC_COLD Allocation<Scalar> allocate_singular(const Mat4<Scalar>& b, const Vec4<Scalar>& demand,
                                                                bool trade, Status status) const noexcept {
    const Mat4<Scalar> sanitized_b = detail::sanitized(b);
    const auto none = [](const Vec4<Scalar>&) { return Vec4<Scalar>::Zero().eval(); };
    return allocate_with(none, false, sanitized_b, detail::row_l1(sanitized_b), demand, trade, status);
  }

  /// Per-axis directions from the solver: thrust per newton, the roll/pitch demand, yaw per
  /// N m. False when one is not finite.
  template <class Solve>
  [[nodiscard]] static bool split_axes(const Solve& solve, const Vec4<Scalar>& limited,
                                       detail::AxisSplit<Scalar>& split) noexcept {
    split.thrust_dir = solve(Vec4<Scalar>::UnitX().eval());
    split.roll_pitch = solve(Vec4<Scalar>(Scalar(0), limited(1), limited(2), Scalar(0)));
    split.yaw_dir = solve(Vec4<Scalar>::UnitW().eval());
    return all_finite(split.thrust_dir) && all_finite(split.roll_pitch) && all_finite(split.yaw_dir);
  }

  /// Directions of detail::fallback_directions (yaw given up), out of line.
  QUADFTC_COLD static void fallback_split(const Mat4<Scalar>& b, const Vec4<Scalar>& limited,
                                          detail::AxisSplit<Scalar>& split) noexcept {
    const Mat4<Scalar> p = detail::fallback_directions(b);
    split.thrust_dir = p.col(0);
    split.roll_pitch = p.col(1) * limited(1) + p.col(2) * limited(2);
    split.yaw_dir = Vec4<Scalar>::Zero();
  }

  /// The steps after the factorisation: limit the demand, take the exact solution when it
  /// fits the range, else split it into per-axis directions (allocate_saturated fits them by
  /// priority); then clip and report. b_used is finite (B, or B sanitised when `regular` is
  /// false).
  template <class Solve>
  [[nodiscard]] Allocation<Scalar> allocate_with(const Solve& solve, bool regular, const Mat4<Scalar>& b_used,
                                                 const Vec4<Scalar>& l1, const Vec4<Scalar>& demand, bool trade,
                                                 Status status) const noexcept {
    const Vec4<Scalar> limited = limit_demand(l1, demand, params_.omega_sq_max);
    // The common case: the exact solution, one solve, fits the range (up to rounding).
    if (regular) {
      const Vec4<Scalar> exact = solve(limited);
      if (in_range(exact)) return clip_and_report(b_used, l1, demand, exact, false, status);
    }
    // Per-axis directions from the same solver (the fallback when singular).
    detail::AxisSplit<Scalar> split;
    const bool split_ok = regular && split_axes(solve, limited, split);
    return allocate_saturated(split, split_ok, b_used, l1, demand, limited, trade, status);
  }

  /// The exact solution again as the sum of the directions, or the priority sequence when it
  /// does not fit. One out-of-line copy for every solver (code size, docs/benchmarks.md).
  QUADFTC_NOINLINE Allocation<Scalar> allocate_saturated(detail::AxisSplit<Scalar>& split, bool split_ok,
                                                         const Mat4<Scalar>& b_used, const Vec4<Scalar>& l1,
                                                         const Vec4<Scalar>& demand, const Vec4<Scalar>& limited,
                                                         bool trade, Status status) const noexcept {
    if (!split_ok) {
      status |= Status::allocation_singular;
      fallback_split(b_used, limited, split);
    }
    split.yaw = split.yaw_dir * limited(3);
    split.inv_thrust = detail::shift_reciprocals(split.thrust_dir);
    split.inv_yaw = detail::shift_reciprocals(split.yaw_dir);
    const Vec4<Scalar> thrust = split.thrust_dir * limited(0);
    const Vec4<Scalar> exact = thrust + split.roll_pitch + split.yaw;
    const bool outside = !in_range(exact);
    return clip_and_report(b_used, l1, demand, outside ? fit(thrust, split, trade) : exact, outside, status);
  }

  /// Clip to the range; unallocated demand; saturated rotors; which axes fell short. Out of
  /// line: every path of allocate ends here (code size, docs/benchmarks.md).
  [[nodiscard]] QUADFTC_NOINLINE Allocation<Scalar> clip_and_report(const Mat4<Scalar>& b_used, const Vec4<Scalar>& l1,
                                                   const Vec4<Scalar>& demand, const Vec4<Scalar>& fitted,
                                                   bool outside, Status status) const noexcept {
    const Scalar lo = params_.omega_sq_min;
    const Scalar hi = params_.omega_sq_max;
    const Scalar speed_tol = speed_tolerance();
    Allocation<Scalar> out;
    // Branch-free clamp (VMAXNM/VMINNM on FPv5); a NaN entry gives lo, as clamp.
    QUADFTC_UNROLL4
    for (int i = 0; i < 4; ++i) out.omega_sq(i) = detail::clamp_branchless(fitted(i), lo, hi);
    out.unallocated = demand - b_used * out.omega_sq;
    // A B so large that B omega_sq overflows the scalar: report the whole demand as missing.
    if (!detail::all_finite_sum(out.unallocated)) replace_overflowed(out.unallocated, demand);
    // Flags: the exact solution left the range; axes whose demand was not met.
    out.saturated = 0u;
    if (outside) {
      status |= Status::rotor_saturated;
      for (int i = 0; i < 4; ++i) {
        const bool at_limit = out.omega_sq(i) <= lo + speed_tol || out.omega_sq(i) >= hi - speed_tol;
        if (at_limit) out.saturated = static_cast<std::uint8_t>(out.saturated | (1u << i));
      }
    }
    const Scalar eps = std::numeric_limits<Scalar>::epsilon();
    const Vec4<Scalar> axis_scale = l1 * hi;
    const auto short_of = [&](int i) {
      return std::abs(out.unallocated(i)) > Scalar(256) * eps * (axis_scale(i) + std::abs(demand(i)));
    };
    if (short_of(0)) status |= Status::thrust_reduced;
    if (short_of(1) || short_of(2)) status |= Status::roll_pitch_reduced;
    if (short_of(3)) status |= Status::yaw_reduced;
    out.status = status;
    return out;
  }

  // cppcheck-suppress constParameter ; Eigen is not on cppcheck's path: unallocated(i) = ... writes
  QUADFTC_COLD static void replace_overflowed(Vec4<Scalar>& unallocated, const Vec4<Scalar>& demand) noexcept {
    for (int i = 0; i < 4; ++i) {
      if (!std::isfinite(unallocated(i))) unallocated(i) = demand(i);
    }
  }

  /// Scale |U| and |tau_psi|, and (tau_phi, tau_theta) jointly, down to twice what the rotor
  /// range can give on that axis (sum_s |B_is| max). Beyond that the demand is infeasible
  /// anyway, and the fitted command depends only on the direction of the roll/pitch and
  /// yaw demands and on where U lies outside the range, so this changes no result; it keeps
  /// huge finite demands from overflowing the directions.
  [[nodiscard]] static Vec4<Scalar> limit_demand(const Vec4<Scalar>& row_l1, const Vec4<Scalar>& w,
                                                 Scalar hi) noexcept {
    const Vec4<Scalar> cap = Scalar(2) * row_l1 * hi;
    Vec4<Scalar> out = w;
    // w is finite (finite_demand) and cap >= 0: clamp_branchless equals clamp here.
    out(0) = detail::clamp_branchless(w(0), -cap(0), cap(0));
    out(3) = detail::clamp_branchless(w(3), -cap(3), cap(3));
    // The common case: roll and pitch within their caps, nothing to scale (w / 1 is w).
    if (!(std::abs(w(1)) > cap(1)) && !(std::abs(w(2)) > cap(2))) return out;
    scale_roll_pitch(cap, w, out);
    return out;
  }
  // cppcheck-suppress constParameter ; Eigen is not on cppcheck's path: out(1) = ... writes
  QUADFTC_COLD static void scale_roll_pitch(const Vec4<Scalar>& cap, const Vec4<Scalar>& w, Vec4<Scalar>& out) noexcept {
    Scalar over = Scalar(1);
    for (int i = 1; i < 3; ++i) {
      const bool big = std::abs(w(i)) > cap(i);
      const Scalar ratio = big ? std::abs(w(i)) / cap(i) : Scalar(1);
      over = ratio > over ? ratio : over;
    }
    out(1) = w(1) / over;
    out(2) = w(2) / over;
  }

  /// The priority sequence; returns the squared speeds before the final clip. trade: yaw
  /// may be traded for thrust in this call (trades()).
  [[nodiscard]] Vec4<Scalar> fit(const Vec4<Scalar>& thrust, const detail::AxisSplit<Scalar>& split,
                                bool trade) const noexcept {
    const Scalar lo = params_.omega_sq_min;
    const Scalar hi = params_.omega_sq_max;
    const Vec4<Scalar>& inv_t = split.inv_thrust;
    switch (params_.priority) {
      case AxisPriority::roll_pitch_yaw_thrust: {
        const Scalar g = detail::max_gain(thrust, split.roll_pitch, inv_t, lo, hi);
        const Vec4<Scalar> rp = thrust + g * split.roll_pitch;
        const Scalar h = detail::max_gain(rp, split.yaw, inv_t, lo, hi);
        const Vec4<Scalar> rpy = rp + h * split.yaw;
        return rpy + detail::best_shift(rpy, inv_t, lo, hi) * split.thrust_dir;
      }
      case AxisPriority::thrust_roll_pitch_yaw: {
        if (!trade) {
          const Vec4<Scalar> t = thrust + detail::best_shift(thrust, inv_t, lo, hi) * split.thrust_dir;
          const Scalar g = detail::max_gain(t, split.roll_pitch, Vec4<Scalar>::Zero().eval(), lo, hi);
          return zero_yaw_fit(t + g * split.roll_pitch, split);
        }
        const Vec4<Scalar> t = hold_thrust(thrust, split);
        // Roll/pitch at zero yaw when the thrust fits there; else yaw is already traded for
        // thrust, and roll/pitch may use it too.
        const Vec4<Scalar> no_shift = Vec4<Scalar>::Zero();
        const Scalar g = detail::max_gain(t, split.roll_pitch, in_range(t) ? no_shift : split.inv_yaw, lo, hi);
        return closest_yaw(t + g * split.roll_pitch, split);
      }
      case AxisPriority::roll_pitch_thrust_yaw:
      default: {
        const Scalar g = detail::max_gain(thrust, split.roll_pitch, inv_t, lo, hi);
        const Vec4<Scalar> rp = thrust + g * split.roll_pitch;
        if (!trade) {
          return zero_yaw_fit(rp + detail::best_shift(rp, inv_t, lo, hi) * split.thrust_dir, split);
        }
        return closest_yaw(hold_thrust(rp, split), split);
      }
    }
  }

  /// p (collective fitted at zero yaw torque) plus the largest fraction of the yaw demand
  /// that keeps every rotor in range.
  [[nodiscard]] Vec4<Scalar> zero_yaw_fit(const Vec4<Scalar>& p, const detail::AxisSplit<Scalar>& split) const noexcept {
    return p + detail::max_gain(p, split.yaw, Vec4<Scalar>::Zero().eval(), params_.omega_sq_min, params_.omega_sq_max) *
                   split.yaw;
  }

  /// Thrust over yaw: the collective of `base` (no yaw in it) moved into the range. First
  /// the shift k along thrust_dir closest to 0 that fits at zero yaw torque, as PX4 does;
  /// then as much of k undone as a yaw torque along yaw_dir makes room for (max_gain with
  /// the yaw direction as the free shift). Returns the point without yaw; closest_yaw adds
  /// it. docs/allocation.md "Yaw traded for thrust".
  [[nodiscard]] Vec4<Scalar> hold_thrust(const Vec4<Scalar>& base, const detail::AxisSplit<Scalar>& split) const noexcept {
    const Scalar lo = params_.omega_sq_min;
    const Scalar hi = params_.omega_sq_max;
    const Scalar k = detail::best_shift(base, split.inv_thrust, lo, hi);
    Vec4<Scalar> shifted = base + k * split.thrust_dir;
    if (k == Scalar(0)) return shifted;
    const Vec4<Scalar> back = -k * split.thrust_dir;
    return shifted + detail::max_gain(shifted, back, split.inv_yaw, lo, hi) * back;
  }

  /// p plus the yaw torque closest to the demand that keeps every rotor in range: the
  /// largest fraction of the demand when p fits at zero yaw, else (yaw traded for thrust by
  /// hold_thrust) the feasible yaw torque closest to the demand, whatever its sign.
  [[nodiscard]] Vec4<Scalar> closest_yaw(const Vec4<Scalar>& p, const detail::AxisSplit<Scalar>& split) const noexcept {
    const Scalar lo = params_.omega_sq_min;
    const Scalar hi = params_.omega_sq_max;
    if (in_range(p)) return p + detail::max_gain(p, split.yaw, Vec4<Scalar>::Zero().eval(), lo, hi) * split.yaw;
    const Vec4<Scalar> target = p + split.yaw;
    return target + detail::best_shift(target, split.inv_yaw, lo, hi) * split.yaw_dir;
  }

  AllocatorParams<Scalar> params_;
  bool params_ok_ = true;

  // Refused configuration: no thrust, the demand (finite part) reported unallocated.
  QUADFTC_COLD static Allocation<Scalar> refused(const Vec4<Scalar>& w) noexcept {
    Allocation<Scalar> a;
    a.omega_sq.setZero();
    for (int i = 0; i < 4; ++i) a.unallocated(i) = std::isfinite(w(i)) ? w(i) : Scalar(0);
    a.status = Status::bad_params;
    return a;
  }
};

using Allocatorf = Allocator<float>;
using Allocatord = Allocator<double>;

}  // namespace quadftc
