#include "log_line.hpp"

LogLine& LogLine::text(const char* s) noexcept {
  while (*s != '\0') put(*s++);
  return *this;
}

LogLine& LogLine::u32(std::uint32_t v) noexcept {
  char digits[10];
  std::size_t n = 0;
  do {
    digits[n++] = static_cast<char>('0' + v % 10u);
    v /= 10u;
  } while (v != 0u);
  while (n > 0) put(digits[--n]);
  return *this;
}

LogLine& LogLine::hex(std::uint32_t v) noexcept {
  text("0x");
  for (int shift = 28; shift >= 0; shift -= 4) put("0123456789abcdef"[(v >> shift) & 0xFu]);
  return *this;
}

LogLine& LogLine::tenths(float v) noexcept {
  const bool negative = v < 0.0f;
  float m = (negative ? -v : v) * 10.0f + 0.5f;
  if (!(m < 2.0e9f)) m = 2.0e9f;
  const auto scaled = static_cast<std::uint32_t>(m);
  if (negative && scaled != 0u) put('-');
  u32(scaled / 10u);
  put('.');
  put(static_cast<char>('0' + scaled % 10u));
  return *this;
}

const char* LogLine::c_str() noexcept {
  buffer_[length_] = '\0';
  return buffer_;
}

void LogLine::put(char c) noexcept {
  if (length_ + 1 < sizeof(buffer_)) buffer_[length_++] = c;
}
