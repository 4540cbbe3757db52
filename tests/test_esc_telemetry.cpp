// Bidirectional DShot telemetry (esc_telemetry.hpp). References:
// - frames worked out by hand from the protocol's description (docs/integration.md, "Rotor-speed
//   telemetry"): the word's fields and inverted checksum, the GCR symbols, the line levels and
//   the edge times, written out below bit by bit;
// - the checksum's power: every single-bit error of the 20 GCR bits is caught, for every word;
// - rpm = 60e6 / (period * pole pairs) by arithmetic.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <vector>

#include "quadftc/esc_protocol.hpp"
#include "quadftc/esc_telemetry.hpp"

namespace {

using quadftc::DshotExtendedType;
using quadftc::DshotTelemetry;
using quadftc::DshotTelemetryError;
using quadftc::DshotTelemetryKind;

// period 1000 us: 1000 >> 1 = 500 <= 511, so e = 1, m = 500 = 0x1F4, v = 1 << 9 | 500 = 0x3F4.
// Checksum of v: 3 ^ F ^ 4 = 0011 ^ 1111 ^ 0100 = 1000; inverted 0111 = 7. Word 0x3F47.
constexpr std::uint16_t kWord1000 = 0x3F47u;
// GCR symbols: 3 -> 10011, F -> 01111, 4 -> 11101, 7 -> 10111.
constexpr std::uint32_t kGcr1000 = 0b10011'01111'11101'10111u;
// Line: start bit 0, then the level changes at each GCR one:
// GCR   1 0 0 1 1 | 0 1 1 1 1 | 1 1 1 0 1 | 1 0 1 1 1
// level 1 1 1 0 1 | 1 0 1 0 1 | 0 1 0 0 1 | 0 0 1 0 1
constexpr std::uint32_t kLine1000 = 0b0'11101'10101'01001'00101u;
// Bit times that start with an edge: the start bit (0) and the GCR ones (1-20).
const std::vector<int> kEdgeBits1000 = {0, 1, 4, 5, 7, 8, 9, 10, 11, 12, 13, 15, 16, 18, 19, 20};

std::vector<std::uint16_t> edge_counts(const std::vector<int>& bits, std::uint32_t ticks_per_bit, std::uint16_t start,
                                       double jitter_bits) {
  std::vector<std::uint16_t> c;
  for (std::size_t k = 0; k < bits.size(); ++k) {
    // alternate early and late edges by jitter_bits
    const double t = (bits[k] + (k % 2 == 0 ? jitter_bits : -jitter_bits)) * ticks_per_bit;
    c.push_back(static_cast<std::uint16_t>(start + static_cast<std::uint32_t>(std::lround(t < 0 ? 0 : t))));
  }
  return c;
}

TEST(EscTelemetry, HandWorkedEprmFrame) {
  EXPECT_EQ(quadftc::dshot_telemetry_word(1000u), kWord1000);
  EXPECT_EQ(quadftc::gcr_encode(kWord1000), kGcr1000);
  EXPECT_EQ(quadftc::gcr_line(kGcr1000), kLine1000);

  for (const DshotTelemetry& t : {quadftc::decode_dshot_word(kWord1000), quadftc::decode_dshot_gcr(kGcr1000),
                                  quadftc::decode_dshot_line(kLine1000)}) {
    EXPECT_EQ(t.kind, DshotTelemetryKind::erpm);
    EXPECT_EQ(t.error, DshotTelemetryError::none);
    EXPECT_EQ(t.word, kWord1000);
    EXPECT_EQ(t.period_us, 1000u);
    // 60e6 / 1000 us = 60,000 eRPM; 7 pole pairs: 8,571.43 rpm.
    EXPECT_NEAR(quadftc::dshot_rotor_speed<double>(t, 7), 60000.0 / 7.0, 1e-9);
    EXPECT_NEAR(quadftc::dshot_rotor_speed<float>(t, 7), 8571.4286f, 0.01f);
  }
  EXPECT_EQ(quadftc::dshot_period_us<double>(60000.0 / 7.0, 7), 1000u);
}

TEST(EscTelemetry, EdgesOfTheHandWorkedFrame) {
  // DShot600 replies at 750 kbit/s: 144 counts per bit on a 108 MHz timer.
  // Each interval is rounded to whole bits: edges within a quarter bit of their place decode.
  for (const double jitter : {0.0, 0.15, 0.24}) {
    for (const std::uint16_t start : {std::uint16_t{100u}, std::uint16_t{65000u}}) {  // the second wraps
      const std::vector<std::uint16_t> c = edge_counts(kEdgeBits1000, 144u, start, jitter);
      const DshotTelemetry t = quadftc::decode_dshot_edges(c.data(), c.size(), 144u);
      EXPECT_EQ(t.error, DshotTelemetryError::none) << jitter << " " << start;
      EXPECT_EQ(t.period_us, 1000u);
    }
  }
  // The line's return to idle after the last bit (bit time 21) is not part of the reply.
  std::vector<int> with_idle = kEdgeBits1000;
  with_idle.push_back(21);
  std::vector<std::uint16_t> c = edge_counts(with_idle, 144u, 7u, 0.0);
  EXPECT_EQ(quadftc::decode_dshot_edges(c.data(), c.size(), 144u).period_us, 1000u);
  // A missing edge shifts the levels: the GCR or the checksum fails.
  std::vector<int> missing = kEdgeBits1000;
  missing.erase(missing.begin() + 5);
  c = edge_counts(missing, 144u, 7u, 0.0);
  EXPECT_EQ(quadftc::decode_dshot_edges(c.data(), c.size(), 144u).kind, DshotTelemetryKind::invalid);
  // Two edges within half a bit, no edges, no bit time.
  const std::uint16_t glitch[] = {10u, 20u, 200u};
  EXPECT_EQ(quadftc::decode_dshot_edges(glitch, 3u, 144u).error, DshotTelemetryError::bit_count);
  EXPECT_EQ(quadftc::decode_dshot_edges(glitch, 0u, 144u).error, DshotTelemetryError::bit_count);
  EXPECT_EQ(quadftc::decode_dshot_edges(nullptr, 3u, 144u).error, DshotTelemetryError::bit_count);
  EXPECT_EQ(quadftc::decode_dshot_edges(glitch, 3u, 0u).error, DshotTelemetryError::bit_count);
}

TEST(EscTelemetry, StoppedMotorAndExtendedWords) {
  // 0x0FFF: checksum F ^ F ^ F = F, inverted 0: word 0xFFF0; the motor stands.
  EXPECT_EQ(quadftc::dshot_telemetry_word(0u), 0xFFF0u);
  EXPECT_EQ(quadftc::dshot_telemetry_word(511u << 7u), 0xFFF0u);       // the longest period
  EXPECT_EQ(quadftc::dshot_telemetry_word((511u << 7u) + 1u), 0xFFF0u);  // beyond it
  const DshotTelemetry stopped = quadftc::decode_dshot_word(0xFFF0u);
  EXPECT_EQ(stopped.kind, DshotTelemetryKind::erpm);
  EXPECT_EQ(stopped.period_us, 0u);
  EXPECT_EQ(quadftc::dshot_rotor_speed<double>(stopped, 7), 0.0);

  // Temperature 45 degC: v = 0x2 << 8 | 0x2D = 0x22D; 2 ^ 2 ^ D = D, inverted 2: 0x22D2.
  // e = 0x22D >> 9 = 1 with the mantissa's top bit clear: not an eRPM word.
  EXPECT_EQ(quadftc::dshot_extended_word(DshotExtendedType::temperature, 45u), 0x22D2u);
  const DshotTelemetry temp = quadftc::decode_dshot_word(0x22D2u);
  EXPECT_EQ(temp.kind, DshotTelemetryKind::extended);
  EXPECT_EQ(temp.type, DshotExtendedType::temperature);
  EXPECT_EQ(temp.data, 45u);
  EXPECT_EQ(quadftc::dshot_rotor_speed<double>(temp, 7), static_cast<double>(quadftc::kNoRotorSpeed));

  // v = 0 (e = 0, m = 0): checksum inverted F, word 0x000F: a period of 0 is no speed.
  const DshotTelemetry zero = quadftc::decode_dshot_word(0x000Fu);
  EXPECT_EQ(zero.error, DshotTelemetryError::zero_period);
  EXPECT_EQ(quadftc::dshot_rotor_speed<double>(zero, 7), static_cast<double>(quadftc::kNoRotorSpeed));
  // No pole pairs: no speed.
  EXPECT_EQ(quadftc::dshot_rotor_speed<double>(quadftc::decode_dshot_word(kWord1000), 0),
            static_cast<double>(quadftc::kNoRotorSpeed));
}

TEST(EscTelemetry, BadFramesAreNamed) {
  // The uninverted checksum (plain DShot's) fails: 0x3F48.
  EXPECT_EQ(quadftc::decode_dshot_word(0x3F48u).error, DshotTelemetryError::checksum);
  // 00000 is no GCR symbol.
  EXPECT_EQ(quadftc::decode_dshot_gcr(kGcr1000 & ~0x1Fu).error, DshotTelemetryError::gcr_symbol);
  // A line that does not start low.
  EXPECT_EQ(quadftc::decode_dshot_line(kLine1000 | (1u << 20u)).error, DshotTelemetryError::start_bit);
}

TEST(EscTelemetry, EveryWordRoundTripsAndEverySingleBitErrorIsCaught) {
  int words = 0;
  for (unsigned v = 0; v < 4096u; ++v) {
    const std::uint16_t word = static_cast<std::uint16_t>((v << 4u) | (~(v ^ (v >> 4u) ^ (v >> 8u)) & 0xFu));
    const std::uint32_t gcr = quadftc::gcr_encode(word);
    const DshotTelemetry t = quadftc::decode_dshot_line(quadftc::gcr_line(gcr));
    ASSERT_EQ(t.word, word) << v;
    ASSERT_NE(t.error, DshotTelemetryError::checksum) << v;
    for (unsigned b = 0; b < 20u; ++b) {
      const DshotTelemetry bad = quadftc::decode_dshot_gcr(gcr ^ (1u << b));
      ASSERT_EQ(bad.kind, DshotTelemetryKind::invalid) << v << " bit " << b;
    }
    ++words;
  }
  EXPECT_EQ(words, 4096);
}

TEST(EscTelemetry, PeriodResolutionIsTheMantissa) {
  // Every period the word can hold comes back truncated to its 9-bit mantissa; e = 7, m = 511
  // is the code of a standing motor.
  EXPECT_EQ(quadftc::decode_dshot_word(quadftc::dshot_telemetry_word(511u << 7u)).period_us, 0u);
  for (std::uint32_t p = 1u; p < (511u << 7u); ++p) {
    unsigned e = 0u;
    while ((p >> e) > 511u) ++e;
    const DshotTelemetry t = quadftc::decode_dshot_word(quadftc::dshot_telemetry_word(p));
    ASSERT_EQ(t.kind, DshotTelemetryKind::erpm) << p;
    ASSERT_EQ(t.period_us, (p >> e) << e) << p;
    ASSERT_LE(p - t.period_us, p / 256u) << p;  // within 1 / 256 once the mantissa is full
  }
}

TEST(EscTelemetry, BidirectionalCommandFrameInvertsTheChecksum) {
  // 1046 without telemetry: v = 0x82C, checksum 8 ^ 2 ^ C = 6 (plain frame 0x82C6); inverted 9.
  EXPECT_EQ(quadftc::dshot_frame(1046u, false, true), 0x82C9u);
  EXPECT_EQ(quadftc::dshot_frame(1046u, false, false), 0x82C6u);
  quadftc::DshotEscParams<float> p = quadftc::esc_presets::dshot<float>(quadftc::EscProtocol::dshot600, 54e6f, 12000.0f);
  p.bidirectional = true;
  const quadftc::DshotEsc<float> esc(p);
  EXPECT_EQ(esc.stop(), 0x000Fu);  // value 0, checksum 0 inverted
  const std::uint32_t f = esc.command(6000.0f);
  const unsigned v = f >> 4u;
  EXPECT_EQ(f & 0xFu, ~(v ^ (v >> 4u) ^ (v >> 8u)) & 0xFu);
}

}  // namespace
