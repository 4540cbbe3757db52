#pragma once
// One log line in a fixed buffer; integers and fixed-point numbers formatted by hand (no
// printf family in the image). Out of line in log_line.cpp: the log is not a hot path and
// inlining every call would cost kilobytes of flash.

#include <cstddef>
#include <cstdint>

class LogLine {
 public:
  LogLine& text(const char* s) noexcept;
  LogLine& u32(std::uint32_t v) noexcept;
  LogLine& hex(std::uint32_t v) noexcept;
  /// `v` with one decimal, e.g. -12.3 (magnitudes above 2e8 are clipped).
  LogLine& tenths(float v) noexcept;
  [[nodiscard]] const char* c_str() noexcept;

 private:
  void put(char c) noexcept;
  char buffer_[400] = {};
  std::size_t length_ = 0;
};
