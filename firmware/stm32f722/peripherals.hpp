#pragma once
// The other peripherals of the example, register level (RM0431):
// - TIM6: a 1 kHz update interrupt that watches the IMU's data-ready deadline (the control
//   step itself runs on the MPU-9250 data-ready interrupt, mpu9250.hpp).
// - IWDG: the independent watchdog, refreshed by the control path.
// - USART1 TX on PA9, RX on PA10 (AF7), 115200 baud from the 108 MHz APB2 clock: the log
//   and the one-letter arm / disarm commands.
// The ESC outputs are in esc_output.hpp.

#include <cstdint>

namespace control_timer {

/// TIM6 update interrupt at `rate_hz` (NVIC priority `priority`, 0 = highest).
void init(std::uint32_t rate_hz, std::uint32_t priority) noexcept;

/// Clears the update flag; call first in the handler.
void acknowledge() noexcept;

}  // namespace control_timer

namespace watchdog {

/// Starts the IWDG with a timeout of `timeout_ms` nominal (LSI at 32 kHz; the LSI's spread
/// in the data sheet scales it). Once started it cannot be stopped until reset.
void start(std::uint32_t timeout_ms) noexcept;

/// Reloads the counter.
void kick() noexcept;

}  // namespace watchdog

namespace uart {

void init() noexcept;

/// Blocking write of a NUL-terminated string (main loop only, never from the ISR).
void write(const char* text) noexcept;

/// The received byte, or -1 when none is waiting (errors are cleared and dropped).
[[nodiscard]] int read() noexcept;

}  // namespace uart
