#pragma once
// The other peripherals of the example, register level (RM0431):
// - TIM3 channels 1-4 on PA6, PA7, PB0, PB1 (AF2): the four ESC pulses, counting at
//   108 MHz so compare values are the RotorOutput ticks of presets::paper_pwm().
// - TIM6: the 1 kHz update interrupt that runs the control step.
// - USART1 TX on PA9 (AF7), 115200 baud from the 108 MHz APB2 clock: the log.

#include <cstdint>

namespace pwm {

/// ESC frame rate. Eq. (35) pulses are 7-19 us (Multishot-like), so any frame longer than
/// about 20 us works; 4 kHz leaves the ESC a gap and updates within each control period.
constexpr std::uint32_t frame_hz = 4000u;

/// TIM3 in PWM mode 1 with preloaded compares; outputs start at `idle_ticks`.
void init(std::uint32_t idle_ticks) noexcept;

/// New compare values, taken at the next update event (preload), so a frame never
/// carries half of an old and half of a new command.
void write(const std::uint32_t (&compare_ticks)[4]) noexcept;

}  // namespace pwm

namespace control_timer {

/// TIM6 update interrupt at `rate_hz` (NVIC priority `priority`, 0 = highest).
void init(std::uint32_t rate_hz, std::uint32_t priority) noexcept;

/// Clears the update flag; call first in the handler.
void acknowledge() noexcept;

}  // namespace control_timer

namespace uart {

void init() noexcept;

/// Blocking write of a NUL-terminated string (main loop only, never from the ISR).
void write(const char* text) noexcept;

}  // namespace uart
