#include "peripherals.hpp"

#include "board.hpp"
#include "registers.hpp"

using stm32::reg;

namespace {

void set_alternate(stm32::Address port, unsigned pin, std::uint32_t af) noexcept {
  const std::uint32_t shift = 2u * pin;
  reg(port + stm32::gpio::moder) = (reg(port + stm32::gpio::moder) & ~(3u << shift)) |
                                   (static_cast<std::uint32_t>(stm32::gpio::Mode::alternate) << shift);
  const stm32::Address afr = port + (pin < 8 ? stm32::gpio::afrl : stm32::gpio::afrh);
  const std::uint32_t af_shift = 4u * (pin % 8u);
  reg(afr) = (reg(afr) & ~(0xFu << af_shift)) | (af << af_shift);
}

}  // namespace

namespace control_timer {

void init(std::uint32_t rate_hz, std::uint32_t priority) noexcept {
  reg(stm32::rcc::apb1enr) = reg(stm32::rcc::apb1enr) | stm32::rcc::tim6_en;
  stm32::read_back(stm32::rcc::apb1enr);
  const stm32::Address t = stm32::tim::tim6;
  constexpr std::uint32_t prescaled_hz = 1000000u;  // 1 MHz counter
  reg(t + stm32::tim::psc) = board::apb1_timer_hz / prescaled_hz - 1u;
  reg(t + stm32::tim::arr) = prescaled_hz / rate_hz - 1u;
  reg(t + stm32::tim::egr) = stm32::tim::update_generation;
  reg(t + stm32::tim::sr) = 0u;
  reg(t + stm32::tim::dier) = stm32::tim::update_interrupt;

  // NVIC: the STM32F7 implements the upper 4 priority bits of each byte.
  const unsigned irq = stm32::nvic::tim6_dac_irq;
  stm32::reg8(stm32::nvic::ipr0 + irq) = static_cast<std::uint8_t>(priority << 4);
  reg(stm32::nvic::iser0 + 4u * (irq / 32u)) = stm32::bit(irq % 32u);
  reg(t + stm32::tim::cr1) = stm32::tim::counter_enable;
}

[[gnu::section(".itcm_text.control_timer_acknowledge")]] void acknowledge() noexcept {
  reg(stm32::tim::tim6 + stm32::tim::sr) = 0u;
  // The write must reach the timer before the handler returns, or the interrupt re-enters.
  stm32::data_sync();
}

}  // namespace control_timer

namespace watchdog {

void start(std::uint32_t timeout_ms) noexcept {
  // RM0431, IWDG "Configuring the IWDG when the window option is disabled": start (this also
  // starts the LSI), unlock PR/RLR, prescaler /32 (PR = 3: 1 kHz from the 32 kHz LSI),
  // reload, wait for the update flags, refresh.
  reg(stm32::iwdg::kr) = stm32::iwdg::key_start;
  reg(stm32::iwdg::kr) = stm32::iwdg::key_access;
  reg(stm32::iwdg::pr) = 3u;
  const std::uint32_t reload = timeout_ms > 4096u ? 4095u : timeout_ms == 0u ? 1u : timeout_ms - 1u;
  reg(stm32::iwdg::rlr) = reload;
  while ((reg(stm32::iwdg::sr) & stm32::iwdg::sr_busy) != 0u) {
  }
  reg(stm32::iwdg::kr) = stm32::iwdg::key_reload;
}

[[gnu::section(".itcm_text.watchdog_kick")]] void kick() noexcept { reg(stm32::iwdg::kr) = stm32::iwdg::key_reload; }

}  // namespace watchdog

namespace uart {

void init() noexcept {
  reg(stm32::rcc::ahb1enr) = reg(stm32::rcc::ahb1enr) | stm32::rcc::gpioa_en;
  reg(stm32::rcc::apb2enr) = reg(stm32::rcc::apb2enr) | stm32::rcc::usart1_en;
  stm32::read_back(stm32::rcc::apb2enr);
  constexpr std::uint32_t af7_usart1 = 7u;
  set_alternate(stm32::gpio::port_a, 9, af7_usart1);
  set_alternate(stm32::gpio::port_a, 10, af7_usart1);
  constexpr std::uint32_t baud = 115200u;
  reg(stm32::usart1::brr) = (board::apb2_hz + baud / 2u) / baud;  // oversampling by 16
  reg(stm32::usart1::cr1) = stm32::usart1::tx_enable | stm32::usart1::rx_enable | stm32::usart1::enable;
}

int read() noexcept {
  const std::uint32_t isr = reg(stm32::usart1::isr);
  if ((isr & stm32::usart1::overrun) != 0u) reg(stm32::usart1::icr) = stm32::usart1::clear_errors;
  if ((isr & stm32::usart1::rx_not_empty) == 0u) return -1;
  return static_cast<int>(reg(stm32::usart1::rdr) & 0xFFu);
}

void write(const char* text) noexcept {
  for (; *text != '\0'; ++text) {
    while ((reg(stm32::usart1::isr) & stm32::usart1::tx_empty) == 0u) {
    }
    reg(stm32::usart1::tdr) = static_cast<std::uint8_t>(*text);
  }
}

}  // namespace uart
