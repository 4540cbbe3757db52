#pragma once
// InvenSense MPU-9250 on SPI1 (mode 3), register level. Facts from the MPU-9250 Product
// Specification (PS-MPU-9250A-01) and Register Map (RM-MPU-9250A-00): SPI at most 1 MHz
// for configuration and 20 MHz for sensor reads; bit 7 of the first byte selects a read;
// WHO_AM_I (0x75) reads 0x71; ACCEL_XOUT_H (0x3B) starts 14 big-endian bytes: accel x, y, z,
// temperature, gyro x, y, z. Full scale here: +-2000 deg/s (16.4 LSB per deg/s) and +-16 g
// (2048 LSB per g).
//
// Pins (adapt to the board): PB3 SCK, PB4 MISO, PB5 MOSI (AF5), PA4 chip select.
// The magnetometer (AK8963) sits behind the MPU-9250's internal I2C master; this example
// runs the attitude loop on gyro + accelerometer, as the paper's Section 4 does.

#include <cstdint>

namespace mpu9250 {

struct RawSample {
  std::int16_t accel[3];
  std::int16_t temperature;
  std::int16_t gyro[3];
};

constexpr float gyro_lsb_per_dps = 16.4f;
constexpr float accel_lsb_per_g = 2048.0f;

/// SPI1 and the chip-select pin; resets and configures the sensor. False when WHO_AM_I
/// does not answer 0x71.
[[nodiscard]] bool init() noexcept;

/// One 14-byte burst read at the fast SPI clock (about 16 us of bus time at 13.5 MHz).
[[nodiscard]] RawSample read() noexcept;

}  // namespace mpu9250
