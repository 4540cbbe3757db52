// Reset entry, vector table and fault handlers of the STM32F722 example: FPU on,
// .itcm_text/.data copied, .bss zeroed, static constructors, then firmware_main(). Written
// from RM0431 ("Nested vectored interrupt controller (NVIC)": the vector table, 16 system
// entries then the peripheral interrupts by position) and the Armv7-M ARM (exception
// entry, the stack pointer).
//
// Every fault (NMI, HardFault, MemManage, BusFault, UsageFault) and every unexpected
// interrupt goes to fault_entry: it first points the stack at the top of its region again
// (a fault from a stack overflow leaves SP below DTCM, stm32f722.ld), then forces the ESC
// lines low and stops the timers (esc_output::emergency_stop) and waits for the watchdog,
// which resets the board into the ESC start-up hold.

#include <cstdint>
#include <initializer_list>

#include "esc_output.hpp"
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
void fault_entry();
[[noreturn]] void fault_stop();
void imu_data_ready_handler();  // EXTI4, main.cpp
void imu_deadline_handler();    // TIM6 update, main.cpp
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
  for (Handler& e : h.entry) e = fault_entry;  // NMI, faults and unexpected interrupts
  h.entry[0] = reset_handler;
  for (unsigned reserved : {7u, 8u, 9u, 10u, 13u}) h.entry[reserved - 1] = nullptr;
  h.entry[system_vectors + stm32::nvic::exti4_irq - 1] = imu_data_ready_handler;
  h.entry[system_vectors + stm32::nvic::tim6_dac_irq - 1] = imu_deadline_handler;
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

// No stack is trusted on entry: SP back to the top of the stack region, then C++.
extern "C" [[gnu::naked]] void fault_entry() {
  __asm volatile(
      "movw r0, #:lower16:__stack_top\n"
      "movt r0, #:upper16:__stack_top\n"
      "msr msp, r0\n"
      "b fault_stop\n");
}

extern "C" [[noreturn]] void fault_stop() {
  esc_output::emergency_stop();
  for (;;) {  // the IWDG (when started) resets the board
  }
}

// Placed at the start of flash by the linker script; VTOR points here (main.cpp).
[[gnu::section(".vectors"), gnu::used]] const VectorTable vector_table{__stack_top, make_handlers()};
