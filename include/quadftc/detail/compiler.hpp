#pragma once
/// @file detail/compiler.hpp
/// @brief Portable spellings of compiler hints used on the hot path.

/// Fully unroll the next loop of at most 4 iterations. GCC does not unroll the short
/// triangular loops of a 4x4 elimination at -O2; docs/benchmarks.md gives what that costs
/// on the Cortex-M7.
#if defined(__CPPCHECK__)
#define QUADFTC_UNROLL4  // cppcheck does not parse _Pragma inside a function body
#elif defined(__clang__)
#define QUADFTC_UNROLL4 _Pragma("unroll 4")
#elif defined(__GNUC__)
#define QUADFTC_UNROLL4 _Pragma("GCC unroll 4")
#else
#define QUADFTC_UNROLL4
#endif

/// Keep a rarely taken branch's body out of line (and out of the hot path's registers):
/// the gyro-clip handling of AttitudeLoop runs only while a gyro axis is at its range.
#if defined(__GNUC__) || defined(__clang__)
#define QUADFTC_COLD __attribute__((cold, noinline))
#else
#define QUADFTC_COLD
#endif

/// Keep a function out of line without marking it cold: a path that runs in some flights
/// every step (the allocator's saturation fit) but would otherwise be copied into every
/// caller (docs/benchmarks.md, code size).
#if defined(__GNUC__) || defined(__clang__)
#define QUADFTC_NOINLINE __attribute__((noinline))
#else
#define QUADFTC_NOINLINE
#endif
