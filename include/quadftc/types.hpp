#pragma once
/// @file types.hpp
/// @brief Fixed-size Eigen aliases and per-scalar constants shared by every header.
///
/// Everything is templated on the scalar: float on the MCU, double in analysis. Only
/// fixed-size Eigen types appear in quadftc, so nothing here allocates.

#include <cmath>
#include <limits>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace quadftc {

template <typename Scalar>
using Vec3 = Eigen::Matrix<Scalar, 3, 1>;
template <typename Scalar>
using Vec4 = Eigen::Matrix<Scalar, 4, 1>;
template <typename Scalar>
using Mat3 = Eigen::Matrix<Scalar, 3, 3>;
template <typename Scalar>
using Mat4 = Eigen::Matrix<Scalar, 4, 4>;
/// Unit quaternion, Hamilton product. Eigen stores (x, y, z, w) but constructs from
/// (w, x, y, z); quadftc always names the parts w() = r0 and vec() = r.
template <typename Scalar>
using Quat = Eigen::Quaternion<Scalar>;

/// Per-scalar constants (no double literal reaches float code).
template <typename Scalar>
struct Constants {
  static constexpr Scalar pi() noexcept { return static_cast<Scalar>(3.14159265358979323846L); }
  static constexpr Scalar epsilon() noexcept { return std::numeric_limits<Scalar>::epsilon(); }
  static constexpr Scalar deg_to_rad() noexcept { return pi() / static_cast<Scalar>(180); }
  static constexpr Scalar rad_to_deg() noexcept { return static_cast<Scalar>(180) / pi(); }
  /// Standard gravity [m/s^2].
  static constexpr Scalar standard_gravity() noexcept { return static_cast<Scalar>(9.80665L); }
};

/// True when every coefficient is finite (no NaN, no infinity).
template <typename Derived>
[[nodiscard]] inline bool all_finite(const Eigen::MatrixBase<Derived>& m) noexcept {
  for (Eigen::Index j = 0; j < m.cols(); ++j) {
    for (Eigen::Index i = 0; i < m.rows(); ++i) {
      if (!std::isfinite(m(i, j))) return false;
    }
  }
  return true;
}

/// True when every coefficient of the quaternion is finite.
template <typename Scalar>
[[nodiscard]] inline bool all_finite(const Quat<Scalar>& q) noexcept {
  return all_finite(q.coeffs());
}

/// Clamp without std::clamp's reference semantics; a NaN x returns lo.
template <typename Scalar>
[[nodiscard]] constexpr Scalar clamp(Scalar x, Scalar lo, Scalar hi) noexcept {
  return x > lo ? (x < hi ? x : hi) : lo;
}

namespace detail {

/// The larger of a and b (b when they compare unordered). Where the FPU has VMAXNM/VMINNM
/// (Cortex-M7 FPv5: the m7 toolchain defines QUADFTC_ARM_FPV5) the float forms are one
/// instruction each; there a NaN operand gives the other one.
template <typename Scalar>
[[nodiscard]] inline Scalar max_of(Scalar a, Scalar b) noexcept {
  return a > b ? a : b;
}
template <typename Scalar>
[[nodiscard]] inline Scalar min_of(Scalar a, Scalar b) noexcept {
  return a < b ? a : b;
}
#if defined(QUADFTC_ARM_FPV5)
template <>
[[nodiscard]] inline float max_of<float>(float a, float b) noexcept {
  return __builtin_fmaxf(a, b);
}
template <>
[[nodiscard]] inline float min_of<float>(float a, float b) noexcept {
  return __builtin_fminf(a, b);
}
#endif

/// True when the sum of the coefficients of a fixed-size vector is finite, with one test:
/// s - s is 0 for a finite s and NaN otherwise, and a sum with a NaN or an infinity is not
/// finite, so true means every coefficient is finite. Also false when finite coefficients
/// sum past the largest Scalar (3.4e38 in float); every caller then takes its safe path, as
/// for a non-finite coefficient.
template <typename Scalar, int N>
[[nodiscard]] inline bool all_finite_sum(const Eigen::Matrix<Scalar, N, 1>& x) noexcept {
  Scalar sum = x(0);
  for (int i = 1; i < N; ++i) sum += x(i);
  return sum - sum == Scalar(0);
}

/// clamp(x, lo, hi) of a finite x with lo <= hi, without branches: min(max(x, lo), hi).
/// A NaN x gives lo, as clamp, on both forms of max_of.
template <typename Scalar>
[[nodiscard]] inline Scalar clamp_branchless(Scalar x, Scalar lo, Scalar hi) noexcept {
  return min_of(max_of(x, lo), hi);
}

/// sqrt of x >= 0 (callers select a non-negative argument first): on a hard-float Arm FPU one
/// VSQRT, without the errno branch std::sqrt keeps for a negative argument.
template <typename Scalar>
[[nodiscard]] inline Scalar sqrt_non_negative(Scalar x) noexcept {
  return std::sqrt(x);
}
#if defined(__GNUC__) && defined(__arm__) && defined(__ARM_FP) && (__ARM_FP & 4)
template <>
[[nodiscard]] inline float sqrt_non_negative<float>(float x) noexcept {
  float r;
  __asm__("vsqrt.f32 %0, %1" : "=t"(r) : "t"(x));
  return r;
}
#endif

}  // namespace detail

}  // namespace quadftc
