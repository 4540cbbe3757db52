// Reset entry and vector table of the STM32F722 example: FPU on, .itcm_text/.data copied,
// .bss zeroed, static constructors, then firmware_main(). Written from RM0431 (vector table:
// 16 system entries, then peripheral interrupts by position) and the Armv7-M ARM.

#include <cstdint>
#include <initializer_list>

#include "registers.hpp"

extern "C" {
extern std::uint32_t __itcm_start[], __itcm_end[];
extern const std::uint32_t __itcm_load[];
extern std::uint32_t __data_start[], __data_end[];
extern const std::uint32_t __data_load[];
extern std::uint32_t __bss_start[], __bss_end[];
extern std::uint32_t __stack_top[];
extern void (*const __init_array_start[])();
extern void (*const __init_array_end[])();

void reset_handler();
void default_handler();
void control_timer_handler();  // TIM6 update, main.cpp
}

[[noreturn]] void firmware_main();

namespace {

using Handler = void (*)();

void copy_words(std::uint32_t* dst, std::uint32_t* end, const std::uint32_t* src) noexcept {
  while (dst < end) *dst++ = *src++;
}

[[gnu::noinline]] void start_runtime() {
  copy_words(__itcm_start, __itcm_end, __itcm_load);
  copy_words(__data_start, __data_end, __data_load);
  for (std::uint32_t* p = __bss_start; p < __bss_end; ++p) *p = 0u;
  stm32::data_sync();
  stm32::instruction_sync();  // code was just written to ITCM
  for (auto ctor = __init_array_start; ctor < __init_array_end; ++ctor) (*ctor)();
  firmware_main();
}

constexpr unsigned system_vectors = 16;
constexpr unsigned peripheral_vectors = 98;  // RM0431 vector table, STM32F72x/73x

// Entries 1 .. 16 + 97: the exception and interrupt handlers.
struct Handlers {
  Handler entry[system_vectors + peripheral_vectors - 1];
};

constexpr Handlers make_handlers() noexcept {
  Handlers h{};
  for (Handler& e : h.entry) e = default_handler;
  h.entry[0] = reset_handler;
  for (unsigned reserved : {7u, 8u, 9u, 10u, 13u}) h.entry[reserved - 1] = nullptr;
  h.entry[system_vectors + stm32::nvic::tim6_dac_irq - 1] = control_timer_handler;
  return h;
}

// Entry 0 is the initial main stack pointer, then the handlers.
struct VectorTable {
  std::uint32_t* initial_stack;
  Handlers handlers;
};

}  // namespace

extern "C" void reset_handler() {
  // The FPU must be on before any floating-point instruction runs (CP10, CP11 full access).
  stm32::reg(stm32::scb::cpacr) = stm32::reg(stm32::scb::cpacr) | (0xFu << 20);
  stm32::data_sync();
  stm32::instruction_sync();
  start_runtime();
}

// Unexpected interrupt or fault: stop here with the outputs as they are; a watchdog (not
// part of this example) would reset the board.
extern "C" void default_handler() {
  for (;;) {
  }
}

// Placed at the start of flash by the linker script; VTOR points here (main.cpp).
[[gnu::section(".vectors"), gnu::used]] const VectorTable vector_table{__stack_top, make_handlers()};
