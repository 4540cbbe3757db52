#pragma once
/// @file sim/rng.hpp
/// @brief A small seeded random generator for the simulated sensors: deterministic, no heap,
/// no <random>, the same sequence on the desktop and on the Cortex-M7.
///
/// Conventions: uniform() is in the open interval (0, 1); gaussian() is N(0, 1) by the
/// Box-Muller transform, with the second value of each pair cached. The integer core is the
/// PCG32 permuted congruential generator (O'Neill 2014, "PCG: a family of simple fast
/// space-efficient statistically good algorithms"): a 64-bit LCG state whose top bits are
/// xor-shifted and rotated into a 32-bit output.

#include <cmath>
#include <cstdint>

#include "quadftc/types.hpp"

namespace quadftc::sim {

/// PCG32 (XSH-RR variant) with a uniform and a Gaussian front end.
/// Invariant: the sequence depends only on (seed, stream) and on the calls made.
template <typename Scalar>
class Rng {
 public:
  /// @param seed   any value; equal seeds give equal sequences
  /// @param stream selects one of 2^63 independent sequences (one per sensor axis, say)
  constexpr explicit Rng(std::uint64_t seed = 0x853c49e6748fea9bULL, std::uint64_t stream = 0xda3e39cb94b95bdbULL) noexcept
      : state_(0u), increment_((stream << 1u) | 1u) {
    next_u32();
    state_ += seed;
    next_u32();
  }

  /// Next 32-bit output.
  constexpr std::uint32_t next_u32() noexcept {
    const std::uint64_t old = state_;
    state_ = old * 6364136223846793005ULL + increment_;
    const auto xorshifted = static_cast<std::uint32_t>(((old >> 18u) ^ old) >> 27u);
    const auto rot = static_cast<std::uint32_t>(old >> 59u);
    return (xorshifted >> rot) | (xorshifted << ((32u - rot) & 31u));
  }

  /// Uniform in (0, 1): the top 24 bits, centred in their bin, so 0 and 1 never occur
  /// (24 bits are exact in float and double alike).
  Scalar uniform() noexcept {
    const std::uint32_t top = next_u32() >> 8u;
    return (static_cast<Scalar>(top) + Scalar(0.5)) * (Scalar(1) / Scalar(16777216));
  }

  /// Standard normal sample (Box-Muller; pairs, the second one cached).
  Scalar gaussian() noexcept {
    if (has_spare_) {
      has_spare_ = false;
      return spare_;
    }
    const Scalar u1 = uniform();
    const Scalar u2 = uniform();
    const Scalar radius = std::sqrt(Scalar(-2) * std::log(u1));
    const Scalar angle = Scalar(2) * Constants<Scalar>::pi() * u2;
    spare_ = radius * std::sin(angle);
    has_spare_ = true;
    return radius * std::cos(angle);
  }

  /// Three independent standard normal samples.
  Vec3<Scalar> gaussian3() noexcept {
    const Scalar a = gaussian();
    const Scalar b = gaussian();
    const Scalar c = gaussian();
    return Vec3<Scalar>(a, b, c);
  }

 private:
  std::uint64_t state_;
  std::uint64_t increment_;
  Scalar spare_ = Scalar(0);
  bool has_spare_ = false;
};

using Rngf = Rng<float>;
using Rngd = Rng<double>;

}  // namespace quadftc::sim
