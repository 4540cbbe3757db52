// libFuzzer target: the ULog reader (tools/ulog.hpp) and the replay extraction on arbitrary
// bytes. The input is a ULog body after a valid 16-byte header (so the fuzzer reaches the
// definitions and data), or, when the first byte is odd, the raw input as the whole file.
// Properties: parse() never reads outside the buffer (ASan) and either succeeds or names an
// error; every accessor stays in range on whatever it accepted; extraction after a
// successful parse yields finite, time-ordered samples.

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "fuzz_input.hpp"
#include "quadftc/tools/rotor_loss_replay.hpp"
#include "quadftc/tools/ulog.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  namespace ulog = quadftc::tools::ulog;
  std::vector<std::uint8_t> bytes;
  if (size > 0 && (data[0] & 1u) != 0u) {
    bytes.assign(data + 1, data + size);
  } else {
    const std::uint8_t header[16] = {0x55, 0x4c, 0x6f, 0x67, 0x01, 0x12, 0x35, 0x01, 0, 0, 0, 0, 0, 0, 0, 0};
    bytes.assign(header, header + 16);
    if (size > 0) bytes.insert(bytes.end(), data + 1, data + size);
  }
  ulog::Log log;
  const bool ok = log.parse(bytes);
  QUADFTC_FUZZ_CHECK(ok || !log.error().empty());
  if (!ok) return 0;
  for (const ulog::Subscription& s : log.subscriptions()) {
    QUADFTC_FUZZ_CHECK(s.required_size <= s.size);
    for (std::size_t r = 0; r < s.records.size(); ++r) {
      QUADFTC_FUZZ_CHECK(s.records[r].first + s.records[r].second <= bytes.size());
      QUADFTC_FUZZ_CHECK(s.records[r].second >= s.required_size);
      for (std::size_t f = 0; f < s.layout.size(); ++f) {
        double v = 0.0;
        (void)log.value(s, r, f, 0, v);
        (void)log.value(s, r, f, s.layout[f].count, v);  // one past the end: refused
      }
      std::uint64_t t = 0;
      (void)log.timestamp_us(s, r, t);
    }
  }
  quadftc::tools::replay::ReplayData replay;
  std::string error;
  if (quadftc::tools::replay::extract(log, replay, error)) {
    for (std::size_t i = 1; i < replay.imu.size(); ++i) {
      QUADFTC_FUZZ_CHECK(replay.imu[i].time_s > replay.imu[i - 1].time_s);
    }
    for (const auto& s : replay.imu) QUADFTC_FUZZ_CHECK(quadftc::all_finite(s.gyro_rad_s));
  }
  return 0;
}
