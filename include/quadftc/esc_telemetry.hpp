#pragma once
/// @file esc_telemetry.hpp
/// @brief Bidirectional DShot telemetry: the ESC's reply frame -> rotor speed (docs/integration.md,
/// "Rotor-speed telemetry").
///
/// With bidirectional DShot the flight controller sends inverted frames whose checksum is
/// inverted (dshot_frame(value, telemetry, true)); about 30 us later the ESC answers on the same
/// wire, at 5/4 of the command's bit rate, with one 16-bit word:
///   eee mmmmmmmmm cccc   the electrical period [us] = m << e, checksum c
///   tttt dddddddd cccc   or, with Extended DShot Telemetry enabled, a non-normalised word
///                        (e != 0 and the top bit of m clear) carrying type t and 8 data bits
/// whose four nibbles XOR to 0xF (the checksum of the 12 upper bits, inverted). A period of
/// 0x0FFF (e = 7, m = 511) means the motor stands. Each nibble is sent as a 5-bit GCR symbol,
/// MSB first (20 bits); on the line a one is a level change, a zero none, after a start bit
/// that takes the idle-high line low (21 bits). These are the published protocol's facts
/// (Betaflight, BLHeli_32 and Bluejay implement it); the code is this library's.
///
/// Three ways in, for three capture schemes: decode_dshot_gcr() takes the 20 GCR bits,
/// decode_dshot_line() the 21 sampled line levels, decode_dshot_edges() the timer counts of
/// the line's edges (input capture of both edges by DMA, counts modulo 2^16). Each returns a
/// DshotTelemetry whose error names what was wrong; nothing is guessed. dshot_rotor_speed()
/// turns an eRPM reply into the mechanical speed [rpm] AttitudeLoop::step_measured() takes, and
/// a reply that carries no speed into kNoRotorSpeed, which the loop treats as "no sample of
/// this rotor this step" (the estimator's model stands in for it, docs/theory.md §11.10).
/// The encoding side (dshot_telemetry_word(), gcr_encode(), gcr_line()) is what an ESC sends;
/// the simulator uses it to give the loop telemetry with the protocol's resolution.
/// Eigen-free, constexpr where it can be, no heap, noexcept.

#include <array>
#include <cstddef>
#include <cstdint>

namespace quadftc {

enum class DshotTelemetryKind : std::uint8_t {
  invalid,   ///< no usable reply (see DshotTelemetryError)
  erpm,      ///< an electrical period (or the motor stands)
  extended,  ///< an Extended DShot Telemetry word (temperature, voltage, current, ...)
};

enum class DshotTelemetryError : std::uint8_t {
  none,
  bit_count,    ///< the edges do not make 21 bits at the given bit time
  start_bit,    ///< the line does not start with the low start bit
  gcr_symbol,   ///< a 5-bit group that is not one of the 16 GCR symbols
  checksum,     ///< the four nibbles do not XOR to 0xF
  zero_period,  ///< an eRPM word with period 0
};

/// Extended DShot Telemetry types (the upper nibble of an extended word).
enum class DshotExtendedType : std::uint8_t {
  temperature = 0x2,  ///< data in degC
  voltage = 0x4,      ///< data in 0.25 V
  current = 0x6,      ///< data in A
  debug1 = 0x8,
  debug2 = 0xA,
  stress = 0xC,
  status = 0xE,
};

/// One decoded reply. For erpm: period_us (0 when the motor stands). For extended: type and
/// data. word is the 16 bits received (0 when the GCR did not decode).
struct DshotTelemetry {
  DshotTelemetryKind kind = DshotTelemetryKind::invalid;
  DshotTelemetryError error = DshotTelemetryError::none;
  std::uint16_t word = 0u;
  std::uint32_t period_us = 0u;
  DshotExtendedType type = DshotExtendedType::status;
  std::uint8_t data = 0u;
};

/// The 12-bit payload value 0x0FFF: the motor stands (the longest period the word can hold).
constexpr std::uint16_t dshot_period_stopped = 0x0FFFu;
/// Bits of the reply on the line: start bit + 20 GCR bits.
constexpr unsigned dshot_reply_bits = 21u;
/// Rotor speed of a reply that carries none (see dshot_rotor_speed()).
constexpr float kNoRotorSpeed = -1.0f;

namespace detail {
/// GCR symbol of each nibble 0x0-0xF.
constexpr std::array<std::uint8_t, 16> kGcrSymbol = {0x19u, 0x1Bu, 0x12u, 0x13u, 0x1Du, 0x15u, 0x16u, 0x17u,
                                                     0x1Au, 0x09u, 0x0Au, 0x0Bu, 0x1Eu, 0x0Du, 0x0Eu, 0x0Fu};
/// Nibble of each 5-bit group; 0xFF where the group is not a symbol.
constexpr std::array<std::uint8_t, 32> gcr_inverse() noexcept {
  std::array<std::uint8_t, 32> t{};
  for (std::uint8_t& nibble : t) nibble = 0xFFu;
  for (std::size_t n = 0; n < kGcrSymbol.size(); ++n) t[kGcrSymbol[n]] = static_cast<std::uint8_t>(n);
  return t;
}
constexpr std::array<std::uint8_t, 32> kGcrNibble = gcr_inverse();

/// Inverted checksum of the 12 upper bits v: the four nibbles of (v << 4 | c) then XOR to 0xF.
constexpr unsigned inverted_checksum(unsigned v) noexcept { return ~(v ^ (v >> 4u) ^ (v >> 8u)) & 0xFu; }
}  // namespace detail

// --- The ESC's side: what it sends (tests, simulator) -------------------------------------

/// The reply word of an electrical period [us], as an ESC forms it: the smallest e with
/// period >> e below 512, m = period >> e (truncated); 0 and periods from 511 << 7 us on send
/// 0x0FFF (the motor stands).
[[nodiscard]] constexpr std::uint16_t dshot_telemetry_word(std::uint32_t period_us) noexcept {
  unsigned v = dshot_period_stopped;
  if (period_us > 0u && period_us <= (511u << 7u)) {
    unsigned e = 0u;
    while ((period_us >> e) > 511u) ++e;
    v = (e << 9u) | (period_us >> e);
  }
  return static_cast<std::uint16_t>((v << 4u) | detail::inverted_checksum(v));
}

/// The reply word of an Extended DShot Telemetry value.
[[nodiscard]] constexpr std::uint16_t dshot_extended_word(DshotExtendedType type, std::uint8_t data) noexcept {
  const unsigned v = (static_cast<unsigned>(type) << 8u) | data;
  return static_cast<std::uint16_t>((v << 4u) | detail::inverted_checksum(v));
}

/// The 20 GCR bits of a 16-bit word, the first nibble in the top five bits.
[[nodiscard]] constexpr std::uint32_t gcr_encode(std::uint16_t word) noexcept {
  std::uint32_t g = 0u;
  for (unsigned k = 0u; k < 4u; ++k) g = (g << 5u) | detail::kGcrSymbol[(word >> (12u - 4u * k)) & 0xFu];
  return g;
}

/// The 21 line levels of 20 GCR bits, the first in bit 20: the start bit low, then each one a
/// change of level. Bit b of the result is the level during bit time 20 - b.
[[nodiscard]] constexpr std::uint32_t gcr_line(std::uint32_t gcr20) noexcept {
  unsigned level = 0u;  // the start bit
  std::uint32_t line = 0u;
  for (int b = 19; b >= 0; --b) {
    level ^= (gcr20 >> static_cast<unsigned>(b)) & 1u;
    line |= static_cast<std::uint32_t>(level) << static_cast<unsigned>(b);
  }
  return line;  // bit 20 (the start bit) is 0
}

// --- The flight controller's side ---------------------------------------------------------

/// A reply from its 16-bit word: checksum, then eRPM or extended.
[[nodiscard]] constexpr DshotTelemetry decode_dshot_word(std::uint16_t word) noexcept {
  DshotTelemetry t;
  t.word = word;
  const unsigned w = word;
  if (((w ^ (w >> 4u) ^ (w >> 8u) ^ (w >> 12u)) & 0xFu) != 0xFu) {
    t.error = DshotTelemetryError::checksum;
    return t;
  }
  const unsigned v = w >> 4u;
  const unsigned e = v >> 9u;
  const unsigned m = v & 0x1FFu;
  if (e != 0u && (m & 0x100u) == 0u) {  // not normalised: an extended word
    t.kind = DshotTelemetryKind::extended;
    t.type = static_cast<DshotExtendedType>(v >> 8u);
    t.data = static_cast<std::uint8_t>(v & 0xFFu);
    return t;
  }
  if (v == dshot_period_stopped) {
    t.kind = DshotTelemetryKind::erpm;  // period 0: the motor stands
    return t;
  }
  if (m == 0u) {
    t.error = DshotTelemetryError::zero_period;
    return t;
  }
  t.kind = DshotTelemetryKind::erpm;
  t.period_us = static_cast<std::uint32_t>(m) << e;
  return t;
}

/// A reply from its 20 GCR bits.
[[nodiscard]] constexpr DshotTelemetry decode_dshot_gcr(std::uint32_t gcr20) noexcept {
  unsigned word = 0u;
  for (unsigned k = 0u; k < 4u; ++k) {
    const std::uint8_t n = detail::kGcrNibble[(gcr20 >> (15u - 5u * k)) & 0x1Fu];
    if (n > 0xFu) {
      DshotTelemetry t;
      t.error = DshotTelemetryError::gcr_symbol;
      return t;
    }
    word = (word << 4u) | n;
  }
  return decode_dshot_word(static_cast<std::uint16_t>(word));
}

/// A reply from its 21 sampled line levels (bit 20 the start bit, which must be low).
[[nodiscard]] constexpr DshotTelemetry decode_dshot_line(std::uint32_t line21) noexcept {
  if (((line21 >> 20u) & 1u) != 0u) {
    DshotTelemetry t;
    t.error = DshotTelemetryError::start_bit;
    return t;
  }
  // A one where the level differs from the bit before it (bit 20's predecessor: the start bit).
  return decode_dshot_gcr((line21 ^ (line21 >> 1u)) & 0xFFFFFu);
}

/// A reply from the timer counts of its edges: count[0] the start bit's falling edge, then
/// the edges after it, as a 16-bit input-capture timer records them (differences are taken
/// modulo 2^16). bit_ticks: timer counts per reply bit (the command's bit time * 4 / 5). Each
/// interval between edges is rounded to a whole number of bits (edges within a quarter bit of
/// their place decode); the last level runs to bit 21,
/// and edges at or after bit 21 (the line's return to idle) are not part of the reply. No
/// edge, bit_ticks 0 or two edges within half a bit: DshotTelemetryError::bit_count.
[[nodiscard]] constexpr DshotTelemetry decode_dshot_edges(const std::uint16_t* count, std::size_t n,
                                                          std::uint32_t bit_ticks) noexcept {
  DshotTelemetry bad;
  bad.error = DshotTelemetryError::bit_count;
  if (count == nullptr || n == 0u || bit_ticks == 0u) return bad;
  // marks: a one at each bit time that starts with an edge, the start bit first. After the
  // start bit those are the GCR ones.
  std::uint32_t marks = 1u;
  std::uint32_t bit = 0u;  // bit time of the last edge taken
  for (std::size_t k = 1; k < n; ++k) {
    const std::uint32_t dt = static_cast<std::uint16_t>(count[k] - count[k - 1u]);
    const std::uint32_t len = (dt + bit_ticks / 2u) / bit_ticks;
    if (len == 0u) return bad;
    if (bit + len >= dshot_reply_bits) break;
    marks = (marks << len) | 1u;
    bit += len;
  }
  marks <<= dshot_reply_bits - 1u - bit;  // the last level to the end of the reply
  return decode_dshot_gcr(marks & 0xFFFFFu);
}

/// Mechanical rotor speed [rpm] of a reply, for motors of pole_pairs pole pairs:
/// 60e6 / (period_us * pole_pairs), 0 when the motor stands. A reply that carries no speed
/// (invalid, extended) or pole_pairs < 1 gives kNoRotorSpeed.
template <typename Scalar>
[[nodiscard]] constexpr Scalar dshot_rotor_speed(const DshotTelemetry& t, int pole_pairs) noexcept {
  if (t.kind != DshotTelemetryKind::erpm || pole_pairs < 1) return Scalar(kNoRotorSpeed);
  if (t.period_us == 0u) return Scalar(0);
  return Scalar(60e6f) / (static_cast<Scalar>(t.period_us) * static_cast<Scalar>(pole_pairs));
}

/// The electrical period [us] an ESC measures at a mechanical speed [rpm], rounded to the
/// nearest microsecond; 0 (the motor stands) for speeds at or below 60e6 / (pole_pairs << 16).
template <typename Scalar>
[[nodiscard]] constexpr std::uint32_t dshot_period_us(Scalar speed_rpm, int pole_pairs) noexcept {
  if (!(speed_rpm > Scalar(0)) || pole_pairs < 1) return 0u;
  const Scalar p = Scalar(60e6f) / (speed_rpm * static_cast<Scalar>(pole_pairs));
  return p < Scalar(65536) ? static_cast<std::uint32_t>(p + Scalar(0.5)) : 0u;
}

}  // namespace quadftc
