#pragma once
// The benchmark kernels: each is one flattened, never-inlined function in its own section
// qk_<name>, so its code size is __stop_qk_<name> - __start_qk_<name> (GNU ld provides
// both symbols for a section whose name is a C identifier) and everything it calls from
// quadftc is inlined into it. Library routines it calls (libm sinf, atan2f, ...) are not
// inside the section. A kernel takes the index of a precomputed input sample, so the
// timing loop can cycle through varied inputs and every branch runs.

#include <cstdint>

using KernelFn = void (*)(std::uint32_t sample) noexcept;

struct Kernel {
  const char* name;
  KernelFn run;
  const char* text_begin;
  const char* text_end;
  std::uint32_t state_bytes;  ///< sizeof the objects the kernel keeps between calls (0: none)
};

#define QK_SECTION_SYMBOLS(name) extern "C" const char __start_qk_##name[], __stop_qk_##name[];

#define QK_DEFINE(name)    \
  QK_SECTION_SYMBOLS(name) \
  [[gnu::noinline, gnu::flatten, gnu::section("qk_" #name)]] void qk_##name(std::uint32_t i) noexcept

#define QK_ENTRY(name) Kernel{#name, qk_##name, __start_qk_##name, __stop_qk_##name, 0u}
#define QK_ENTRY_STATE(name, bytes) \
  Kernel{#name, qk_##name, __start_qk_##name, __stop_qk_##name, static_cast<std::uint32_t>(bytes)}

/// Number of distinct input samples the kernels cycle through (a power of two).
constexpr std::uint32_t sample_count = 256u;
constexpr std::uint32_t sample_mask = sample_count - 1u;

/// Fills the input samples (called once, untimed).
void prepare_samples() noexcept;

/// Every kernel of this build, in print order.
const Kernel* kernels_begin() noexcept;
const Kernel* kernels_end() noexcept;

/// sizeof the state the full step keeps between calls (filter, controller, allocator,
/// rotor output): the "controller + filter state" RAM figure.
struct StateSizes {
  std::uint32_t total, filter, controller, allocator, rotor_output;
};
StateSizes full_step_state_bytes() noexcept;

/// Does nothing: the timing loop's own cost, subtracted from every kernel.
void empty_kernel(std::uint32_t sample) noexcept;
