#pragma once
// InvenSense MPU-9250 on SPI1 (mode 3), register level. Facts from the MPU-9250 Product
// Specification (PS-MPU-9250A-01) and Register Map (RM-MPU-9250A-00): SPI at most 1 MHz
// for configuration and 20 MHz for sensor reads; bit 7 of the first byte selects a read;
// WHO_AM_I (0x75) reads 0x71; ACCEL_XOUT_H (0x3B) starts 14 big-endian bytes: accel x, y, z,
// temperature, gyro x, y, z. Full scale here: +-2000 deg/s (16.4 LSB per deg/s) and +-16 g
// (2048 LSB per g).
//
// Pins (adapt to the board): PB3 SCK, PB4 MISO, PB5 MOSI (AF5), PA4 chip select, PC4 the
// sensor's INT pin (data ready, EXTI4). The sensor pulses INT high for 50 us when a new
// sample is in its registers (INT_PIN_CFG = 0, INT_ENABLE.RAW_RDY_EN = 1); the rising edge
// starts the control step, so the loop runs on the sensor's own sample clock.
// The magnetometer (AK8963) sits behind the MPU-9250's internal I2C master; this example
// runs the attitude loop on gyro + accelerometer, as the paper's Section 4 does.

#include <cstdint>

namespace mpu9250 {

struct RawSample {
  std::int16_t accel[3];
  std::int16_t temperature;
  std::int16_t gyro[3];
  std::uint16_t words[7];  ///< the same seven words as read, for the failsafe checks
};

constexpr float gyro_lsb_per_dps = 16.4f;
constexpr float accel_lsb_per_g = 2048.0f;
/// Die temperature: TEMP_OUT / 333.87 + 21 deg C (register map, TEMP_OUT; room offset 0).
constexpr float temperature_lsb_per_c = 333.87f;
constexpr float temperature_offset_c = 21.0f;

/// SPI1, the chip-select and INT pins; resets and configures the sensor with its
/// data-ready interrupt on. False when WHO_AM_I does not answer 0x71.
[[nodiscard]] bool init() noexcept;

/// EXTI4 on the rising edge of PC4 at NVIC priority `priority` (0 = highest).
void data_ready_interrupt_enable(std::uint32_t priority) noexcept;
/// Clears the EXTI4 pending bit; call first in the handler.
void data_ready_acknowledge() noexcept;

/// One 14-byte burst read at the fast SPI clock (120 SPI clocks, 8.9 us of bus time at
/// 13.5 MHz). False when a byte did not complete within the SPI timeout (the chip is
/// deselected and `out` holds what arrived, zeros for the rest).
[[nodiscard]] bool read(RawSample& out) noexcept;

/// Reads WHO_AM_I at the slow (configuration) SPI clock, as the register map requires for
/// registers other than the sensor and interrupt registers; true when it is 0x71.
[[nodiscard]] bool identity_ok() noexcept;

}  // namespace mpu9250
