#pragma once
// Clock tree, caches and the cycle counter of the STM32F722 flight controller.
//
// HSE 8 MHz crystal (change hse_hz for another board) -> PLL: /M=8 -> 1 MHz, xN=432 ->
// 432 MHz VCO, /P=2 -> SYSCLK 216 MHz, /Q=9 -> 48 MHz. AHB 216 MHz, APB1 /4 = 54 MHz,
// APB2 /2 = 108 MHz; timers on an APB with a prescaler above 1 run at twice its clock, so
// TIM3 and TIM6 (APB1) count at 108 MHz, the clock presets::paper_pwm() assumes.
// 216 MHz needs voltage scale 1 with over-drive and 7 flash wait states (RM0431, tables
// "Number of wait states according to CPU clock (HCLK) frequency" at 2.7-3.6 V).

#include <cstdint>

#include "registers.hpp"

namespace board {

constexpr std::uint32_t hse_hz = 8000000u;
constexpr std::uint32_t sysclk_hz = 216000000u;
constexpr std::uint32_t apb1_timer_hz = 108000000u;
constexpr std::uint32_t apb2_hz = 108000000u;

/// HSE + PLL to 216 MHz, over-drive, 7 wait states with ART accelerator and prefetch.
void clock_init() noexcept;

/// L1 instruction and data caches on (invalidated first, Armv7-M ARM B2.2.7).
void caches_enable() noexcept;

/// DWT cycle counter on: cycles() then counts SYSCLK cycles (wraps every ~19.9 s).
void cycle_counter_init() noexcept;
[[nodiscard]] inline std::uint32_t cycles() noexcept { return stm32::reg(stm32::dwt::cyccnt); }

/// TIM3, TIM6 and the IWDG stop while a debugger halts the core (DBGMCU_APB1_FZ): a
/// breakpoint freezes the ESC timer, so no new pulse or DShot frame goes out (the line
/// keeps the level it had), and the watchdog does not reset the halted board.
void debug_freeze_timers() noexcept;

/// Interrupts off/on around the few words the ISR and the main loop share.
inline void interrupts_off() noexcept { __asm volatile("cpsid i" ::: "memory"); }
inline void interrupts_on() noexcept { __asm volatile("cpsie i" ::: "memory"); }

}  // namespace board
