#include "mpu9250.hpp"

#include <initializer_list>

#include "board.hpp"
#include "registers.hpp"

namespace mpu9250 {

using stm32::reg;

namespace {

// Register map
constexpr std::uint8_t reg_smplrt_div = 0x19u;
constexpr std::uint8_t reg_config = 0x1Au;
constexpr std::uint8_t reg_gyro_config = 0x1Bu;
constexpr std::uint8_t reg_accel_config = 0x1Cu;
constexpr std::uint8_t reg_accel_config2 = 0x1Du;
constexpr std::uint8_t reg_int_pin_cfg = 0x37u;
constexpr std::uint8_t reg_int_enable = 0x38u;
constexpr std::uint8_t reg_accel_xout_h = 0x3Bu;
constexpr std::uint8_t reg_user_ctrl = 0x6Au;
constexpr std::uint8_t reg_pwr_mgmt_1 = 0x6Bu;
constexpr std::uint8_t reg_who_am_i = 0x75u;
constexpr std::uint8_t read_flag = 0x80u;
constexpr std::uint8_t who_am_i_mpu9250 = 0x71u;

// Values
constexpr std::uint8_t device_reset = 0x80u;
constexpr std::uint8_t clock_pll = 0x01u;          // auto-select the gyro PLL
constexpr std::uint8_t i2c_interface_off = 0x10u;  // SPI only
constexpr std::uint8_t gyro_dlpf_184hz = 0x01u;    // gyro DLPF 184 Hz, 1 kHz internal rate
constexpr std::uint8_t gyro_2000dps = 0x18u;
constexpr std::uint8_t accel_16g = 0x18u;
constexpr std::uint8_t accel_dlpf_218hz = 0x01u;
constexpr std::uint8_t int_pulse_active_high = 0x00u;  // push-pull, active high, 50 us pulse
constexpr std::uint8_t raw_ready_enable = 0x01u;

// SPI1 on APB2 (108 MHz): BR = 6 -> /128 = 844 kHz (configuration), BR = 2 -> /8 = 13.5 MHz.
constexpr std::uint32_t baud_slow = 6u;
constexpr std::uint32_t baud_fast = 2u;

constexpr unsigned cs_pin = 4;   // PA4
constexpr unsigned int_pin = 4;  // PC4 -> EXTI4

// SPI timeout per byte: a byte takes 0.6 us at 13.5 MHz and 9.5 us at 844 kHz; 20 us of
// cycles covers both with margin and bounds a dead bus at 15 x 20 us = 300 us per read.
constexpr std::uint32_t byte_timeout_cycles = board::sysclk_hz / 50000u;

void delay_cycles(std::uint32_t n) noexcept {
  const std::uint32_t start = board::cycles();
  while (board::cycles() - start < n) {
  }
}
void delay_ms(std::uint32_t ms) noexcept { delay_cycles(ms * (board::sysclk_hz / 1000u)); }

[[gnu::section(".itcm_text.mpu9250_select")]] void select() noexcept { reg(stm32::gpio::port_a + stm32::gpio::bsrr) = stm32::bit(cs_pin + 16); }
[[gnu::section(".itcm_text.mpu9250_deselect")]] void deselect() noexcept { reg(stm32::gpio::port_a + stm32::gpio::bsrr) = stm32::bit(cs_pin); }

void set_speed(std::uint32_t baud) noexcept {
  const std::uint32_t cr1 = stm32::spi1::master | stm32::spi1::cpol | stm32::spi1::cpha |
                            stm32::spi1::ssm | stm32::spi1::ssi | (baud << stm32::spi1::baud_shift);
  reg(stm32::spi1::cr1) = cr1;
  reg(stm32::spi1::cr1) = cr1 | stm32::spi1::enable;
}

// One byte out and in. False when the bus did not complete within byte_timeout_cycles.
[[gnu::section(".itcm_text.mpu9250_transfer")]] bool transfer(std::uint8_t out, std::uint8_t& in) noexcept {
  const std::uint32_t start = board::cycles();
  while ((reg(stm32::spi1::sr) & stm32::spi1::tx_empty) == 0u) {
    if (board::cycles() - start > byte_timeout_cycles) return false;
  }
  stm32::reg8(stm32::spi1::dr) = out;
  while ((reg(stm32::spi1::sr) & stm32::spi1::rx_not_empty) == 0u) {
    if (board::cycles() - start > byte_timeout_cycles) return false;
  }
  in = stm32::reg8(stm32::spi1::dr);
  return true;
}

void write_register(std::uint8_t address, std::uint8_t value) noexcept {
  std::uint8_t ignored = 0u;
  select();
  if (transfer(address, ignored)) static_cast<void>(transfer(value, ignored));
  deselect();
  delay_cycles(board::sysclk_hz / 100000u);  // 10 us between configuration writes
}

// 0 when the bus timed out (never a valid WHO_AM_I).
std::uint8_t read_register(std::uint8_t address) noexcept {
  std::uint8_t value = 0u;
  select();
  const bool ok = transfer(static_cast<std::uint8_t>(address | read_flag), value) && transfer(0u, value);
  deselect();
  return ok ? value : std::uint8_t{0};
}

void set_pin_mode(stm32::Address port, unsigned pin, stm32::gpio::Mode mode) noexcept {
  const std::uint32_t shift = 2u * pin;
  reg(port + stm32::gpio::moder) =
      (reg(port + stm32::gpio::moder) & ~(3u << shift)) | (static_cast<std::uint32_t>(mode) << shift);
  reg(port + stm32::gpio::ospeedr) = reg(port + stm32::gpio::ospeedr) | (3u << shift);  // very high
}

void set_alternate(stm32::Address port, unsigned pin, std::uint32_t af) noexcept {
  set_pin_mode(port, pin, stm32::gpio::Mode::alternate);
  const stm32::Address afr = port + (pin < 8 ? stm32::gpio::afrl : stm32::gpio::afrh);
  const std::uint32_t shift = 4u * (pin % 8u);
  reg(afr) = (reg(afr) & ~(0xFu << shift)) | (af << shift);
}

}  // namespace

bool init() noexcept {
  reg(stm32::rcc::ahb1enr) = reg(stm32::rcc::ahb1enr) | stm32::rcc::gpioa_en | stm32::rcc::gpiob_en;
  reg(stm32::rcc::apb2enr) = reg(stm32::rcc::apb2enr) | stm32::rcc::spi1_en;
  stm32::read_back(stm32::rcc::apb2enr);

  constexpr std::uint32_t af5_spi1 = 5u;
  for (unsigned pin : {3u, 4u, 5u}) set_alternate(stm32::gpio::port_b, pin, af5_spi1);
  deselect();
  set_pin_mode(stm32::gpio::port_a, cs_pin, stm32::gpio::Mode::output);

  reg(stm32::spi1::cr2) = stm32::spi1::data_8bit | stm32::spi1::rx_threshold_8bit;
  set_speed(baud_slow);

  write_register(reg_pwr_mgmt_1, device_reset);
  delay_ms(100);
  write_register(reg_pwr_mgmt_1, clock_pll);
  write_register(reg_user_ctrl, i2c_interface_off);
  if (read_register(reg_who_am_i) != who_am_i_mpu9250) return false;
  write_register(reg_config, gyro_dlpf_184hz);
  write_register(reg_smplrt_div, 0u);  // 1 kHz output rate, one new sample per control step
  write_register(reg_gyro_config, gyro_2000dps);
  write_register(reg_accel_config, accel_16g);
  write_register(reg_accel_config2, accel_dlpf_218hz);
  write_register(reg_int_pin_cfg, int_pulse_active_high);
  write_register(reg_int_enable, raw_ready_enable);

  // INT on PC4: input with pull-down (no sensor, no edge).
  reg(stm32::rcc::ahb1enr) = reg(stm32::rcc::ahb1enr) | stm32::rcc::gpioc_en;
  stm32::read_back(stm32::rcc::ahb1enr);
  const std::uint32_t shift = 2u * int_pin;
  reg(stm32::gpio::port_c + stm32::gpio::moder) = reg(stm32::gpio::port_c + stm32::gpio::moder) & ~(3u << shift);
  reg(stm32::gpio::port_c + stm32::gpio::pupdr) =
      (reg(stm32::gpio::port_c + stm32::gpio::pupdr) & ~(3u << shift)) | (stm32::gpio::pull_down << shift);

  set_speed(baud_fast);
  return true;
}

void data_ready_interrupt_enable(std::uint32_t priority) noexcept {
  reg(stm32::rcc::apb2enr) = reg(stm32::rcc::apb2enr) | stm32::rcc::syscfg_en;
  stm32::read_back(stm32::rcc::apb2enr);
  constexpr std::uint32_t port_c = 2u;
  reg(stm32::syscfg::exticr2) = (reg(stm32::syscfg::exticr2) & ~0xFu) | port_c;  // EXTI4 <- PC4
  reg(stm32::exti::rtsr) = reg(stm32::exti::rtsr) | stm32::bit(int_pin);
  reg(stm32::exti::pr) = stm32::bit(int_pin);  // drop an edge from the configuration
  reg(stm32::exti::imr) = reg(stm32::exti::imr) | stm32::bit(int_pin);
  const unsigned irq = stm32::nvic::exti4_irq;
  stm32::reg8(stm32::nvic::ipr0 + irq) = static_cast<std::uint8_t>(priority << 4);
  reg(stm32::nvic::iser0 + 4u * (irq / 32u)) = stm32::bit(irq % 32u);
}

[[gnu::section(".itcm_text.mpu9250_ack")]] void data_ready_acknowledge() noexcept {
  reg(stm32::exti::pr) = stm32::bit(int_pin);
  stm32::data_sync();  // the clear must land before the handler returns, or it re-enters
}

bool identity_ok() noexcept {
  set_speed(baud_slow);
  const bool ok = read_register(reg_who_am_i) == who_am_i_mpu9250;
  set_speed(baud_fast);
  return ok;
}

// In ITCM with the control step that calls it every period.
[[gnu::section(".itcm_text.mpu9250_read")]] bool read(RawSample& s) noexcept {
  std::uint8_t bytes[14] = {};
  std::uint8_t ignored = 0u;
  select();
  bool ok = transfer(static_cast<std::uint8_t>(reg_accel_xout_h | read_flag), ignored);
  for (unsigned i = 0; ok && i < 14u; ++i) ok = transfer(0u, bytes[i]);
  deselect();
  if (!ok) {  // drop what a half-finished transfer left in the receive FIFO (4 bytes deep)
    for (unsigned i = 0; i < 4u && (reg(stm32::spi1::sr) & stm32::spi1::rx_not_empty) != 0u; ++i) {
      const std::uint8_t dropped = stm32::reg8(stm32::spi1::dr);
      static_cast<void>(dropped);
    }
  }

  for (unsigned i = 0; i < 7u; ++i) {
    s.words[i] = static_cast<std::uint16_t>((bytes[2 * i] << 8) | bytes[2 * i + 1]);
  }
  for (unsigned axis = 0; axis < 3; ++axis) {
    s.accel[axis] = static_cast<std::int16_t>(s.words[axis]);
    s.gyro[axis] = static_cast<std::int16_t>(s.words[4 + axis]);
  }
  s.temperature = static_cast<std::int16_t>(s.words[3]);
  return ok;
}

}  // namespace mpu9250
