// Instructions per call of each quadftc kernel on QEMU's mps2-an500 (Cortex-M7), run with
//   qemu-system-arm -M mps2-an500 -icount shift=0 -nographic
//     -semihosting-config enable=on,target=native -kernel quadftc_m7_bench.elf
// One JSON line per kernel: {"kernel": ..., "instructions_per_call": N,
// "worst_call_instructions": N, "text_bytes": N, "state_bytes": N}, then the state breakdown
// of the full step (tests/m7 reads them).
// Each kernel runs `calls_per_kernel` times, cycling through the varied input samples; the
// cost of the same loop around an empty function is subtracted. Then it runs as many calls
// again, each one timed alone, for the worst call: a kernel that does its heavy work on one
// step in N (the estimator's correction interval) is as slow as that step. Its resolution is
// one SysTick tick (40 instructions), and it is taken after the first pass (past the
// estimators' start-up window).

#include <cstdint>

#include "instruction_counter.hpp"
#include "kernel_registry.hpp"
#include "semihosting.hpp"
#include "text_line.hpp"

namespace {

constexpr std::uint32_t calls_per_kernel = 4096u;

// The timing loop: indirect call through `run`, so every kernel pays the same overhead.
[[gnu::noinline]] std::uint32_t ticks_for(KernelFn run) noexcept {
  const std::uint32_t start = systick::now();
  for (std::uint32_t i = 0; i < calls_per_kernel; ++i) run(i & sample_mask);
  return systick::elapsed(start, systick::now());
}

struct Worst {
  std::uint32_t worst_ticks;  // the slowest call
  std::uint32_t total_ticks;  // all calls: the timing's own cost, averaged, for the empty kernel
};

[[gnu::noinline]] Worst worst_call(KernelFn run) noexcept {
  Worst w{0u, 0u};
  for (std::uint32_t i = 0; i < calls_per_kernel; ++i) {
    const std::uint32_t start = systick::now();
    run(i & sample_mask);
    const std::uint32_t ticks = systick::elapsed(start, systick::now());
    w.worst_ticks = ticks > w.worst_ticks ? ticks : w.worst_ticks;
    w.total_ticks += ticks;
  }
  return w;
}

}  // namespace

int image_main() {
  prepare_samples();
  systick::start();

  // Warm the loop once so both measurements see the same translated code.
  static_cast<void>(ticks_for(empty_kernel));
  const std::uint32_t empty_ticks = ticks_for(empty_kernel);
  static_cast<void>(worst_call(empty_kernel));
  // What one timed call of the empty kernel costs on average [instructions].
  const std::uint32_t timing_cost =
      (worst_call(empty_kernel).total_ticks * systick::instructions_per_tick + calls_per_kernel / 2u) / calls_per_kernel;

  bool ok = true;
  TextLine line;
  for (const Kernel* k = kernels_begin(); k != kernels_end(); ++k) {
    const std::uint32_t ticks = ticks_for(k->run);
    if (ticks <= empty_ticks) ok = false;
    // Rounded to the nearest instruction: ticks * 40 / calls.
    const std::uint32_t net = ticks > empty_ticks ? ticks - empty_ticks : 0u;
    const std::uint32_t per_call = (net * systick::instructions_per_tick + calls_per_kernel / 2u) / calls_per_kernel;
    const std::uint32_t worst_raw = worst_call(k->run).worst_ticks * systick::instructions_per_tick;
    const std::uint32_t worst = worst_raw > timing_cost ? worst_raw - timing_cost : 0u;
    const auto text_bytes = static_cast<std::uint32_t>(k->text_end - k->text_begin);
    line.clear();
    line.text("{\"kernel\": \"").text(k->name).text("\", \"instructions_per_call\": ").u32(per_call);
    line.text(", \"worst_call_instructions\": ").u32(worst);
    line.text(", \"text_bytes\": ").u32(text_bytes).text(", \"state_bytes\": ").u32(k->state_bytes).text("}\n");
    semihosting::write(line.c_str());
  }
  line.clear();
  const StateSizes state = full_step_state_bytes();
  line.text("{\"state\": \"full_step\", \"bytes\": ").u32(state.total);
  line.text(", \"filter\": ").u32(state.filter).text(", \"controller\": ").u32(state.controller);
  line.text(", \"allocator\": ").u32(state.allocator).text(", \"rotor_output\": ").u32(state.rotor_output);
  line.text("}\n");
  semihosting::write(line.c_str());
  return ok ? 0 : 1;
}
