#pragma once
// The few STM32F72x and Cortex-M7 registers this example touches, by address, with the
// bits it uses. Addresses and bit positions are from RM0431 (STM32F72xxx/73xxx reference
// manual: memory map, RCC, PWR, FLASH, GPIO, SPI, USART, TIM chapters) and the Armv7-M
// Architecture Reference Manual (SCB, NVIC, DWT). No vendor header is needed.

#include <cstdint>

namespace stm32 {

using Address = std::uintptr_t;

/// A memory-mapped 32-bit register.
[[nodiscard]] inline volatile std::uint32_t& reg(Address address) noexcept {
  return *reinterpret_cast<volatile std::uint32_t*>(address);
}
/// The same register accessed as one byte (the SPI data register needs 8-bit access,
/// otherwise its FIFO packs two frames).
[[nodiscard]] inline volatile std::uint8_t& reg8(Address address) noexcept {
  return *reinterpret_cast<volatile std::uint8_t*>(address);
}

constexpr std::uint32_t bit(unsigned n) noexcept { return 1u << n; }

/// Reads a register once and discards the value: after an RCC clock enable this makes the
/// enable take effect before the peripheral is touched (RM0431, RCC: "delay after an RCC
/// peripheral clock enabling").
inline void read_back(Address address) noexcept {
  const std::uint32_t value = reg(address);
  static_cast<void>(value);
}

namespace rcc {
constexpr Address base = 0x40023800u;
constexpr Address cr = base + 0x00u;
constexpr Address pllcfgr = base + 0x04u;
constexpr Address cfgr = base + 0x08u;
constexpr Address ahb1enr = base + 0x30u;
constexpr Address apb1enr = base + 0x40u;
constexpr Address apb2enr = base + 0x44u;
// CR
constexpr std::uint32_t hse_on = bit(16), hse_ready = bit(17), pll_on = bit(24), pll_ready = bit(25);
// AHB1ENR / APB1ENR / APB2ENR
constexpr std::uint32_t gpioa_en = bit(0), gpiob_en = bit(1);
constexpr std::uint32_t tim3_en = bit(1), tim6_en = bit(4), pwr_en = bit(28);
constexpr std::uint32_t usart1_en = bit(4), spi1_en = bit(12);
}  // namespace rcc

namespace pwr {
constexpr Address base = 0x40007000u;
constexpr Address cr1 = base + 0x00u;
constexpr Address csr1 = base + 0x04u;
constexpr std::uint32_t vos_scale1 = 3u << 14, over_drive_on = bit(16), over_drive_switch = bit(17);
constexpr std::uint32_t over_drive_ready = bit(16), over_drive_switch_ready = bit(17);
}  // namespace pwr

namespace flash {
constexpr Address acr = 0x40023C00u;
constexpr std::uint32_t prefetch_en = bit(8), art_en = bit(9), art_reset = bit(11);
constexpr std::uint32_t latency_mask = 0xFu;
}  // namespace flash

namespace gpio {
constexpr Address port_a = 0x40020000u;
constexpr Address port_b = 0x40020400u;
constexpr Address moder = 0x00u, ospeedr = 0x08u, pupdr = 0x0Cu, bsrr = 0x18u, afrl = 0x20u, afrh = 0x24u;
enum class Mode : std::uint32_t { input = 0u, output = 1u, alternate = 2u, analog = 3u };
}  // namespace gpio

namespace spi1 {
constexpr Address base = 0x40013000u;
constexpr Address cr1 = base + 0x00u, cr2 = base + 0x04u, sr = base + 0x08u, dr = base + 0x0Cu;
// CR1: CPHA, CPOL (mode 3), master, baud-rate divider field, enable, internal slave select
constexpr std::uint32_t cpha = bit(0), cpol = bit(1), master = bit(2), enable = bit(6);
constexpr std::uint32_t ssi = bit(8), ssm = bit(9);
constexpr unsigned baud_shift = 3;
// CR2: 8-bit frames (DS = 0111) and RXNE at one byte in the FIFO
constexpr std::uint32_t data_8bit = 7u << 8, rx_threshold_8bit = bit(12);
// SR
constexpr std::uint32_t rx_not_empty = bit(0), tx_empty = bit(1), busy = bit(7);
}  // namespace spi1

namespace usart1 {
constexpr Address base = 0x40011000u;
constexpr Address cr1 = base + 0x00u, brr = base + 0x0Cu, isr = base + 0x1Cu, tdr = base + 0x28u;
constexpr std::uint32_t enable = bit(0), rx_enable = bit(2), tx_enable = bit(3);
constexpr std::uint32_t tx_empty = bit(7);
}  // namespace usart1

namespace tim {
constexpr Address tim3 = 0x40000400u;
constexpr Address tim6 = 0x40001000u;
constexpr Address cr1 = 0x00u, dier = 0x0Cu, sr = 0x10u, egr = 0x14u, ccmr1 = 0x18u, ccmr2 = 0x1Cu,
                  ccer = 0x20u, psc = 0x28u, arr = 0x2Cu, ccr1 = 0x34u;
constexpr std::uint32_t counter_enable = bit(0), auto_reload_preload = bit(7);
constexpr std::uint32_t update_interrupt = bit(0), update_flag = bit(0), update_generation = bit(0);
// CCMRx: PWM mode 1 (OCxM = 110) with preload, for the low and high channel of the pair
constexpr std::uint32_t pwm1_preload_low = (6u << 4) | bit(3);
constexpr std::uint32_t pwm1_preload_high = pwm1_preload_low << 8;
}  // namespace tim

namespace scb {
constexpr Address vtor = 0xE000ED08u;
constexpr Address ccr = 0xE000ED14u;
constexpr Address ccsidr = 0xE000ED80u, csselr = 0xE000ED84u, cpacr = 0xE000ED88u;
constexpr Address iciallu = 0xE000EF50u, dcisw = 0xE000EF60u;
constexpr std::uint32_t dcache_en = bit(16), icache_en = bit(17);
}  // namespace scb

namespace nvic {
constexpr Address iser0 = 0xE000E100u;
constexpr Address ipr0 = 0xE000E400u;
constexpr unsigned tim6_dac_irq = 54;
}  // namespace nvic

namespace dwt {
constexpr Address demcr = 0xE000EDFCu;
constexpr Address ctrl = 0xE0001000u, cyccnt = 0xE0001004u, lar = 0xE0001FB0u;
constexpr std::uint32_t trace_enable = bit(24), cycle_counter_enable = bit(0);
constexpr std::uint32_t unlock_key = 0xC5ACCE55u;
}  // namespace dwt

inline void data_sync() noexcept { __asm volatile("dsb 0xF" ::: "memory"); }
inline void instruction_sync() noexcept { __asm volatile("isb 0xF" ::: "memory"); }

}  // namespace stm32
