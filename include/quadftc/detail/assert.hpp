#pragma once
/// @file detail/assert.hpp
/// @brief Contract checks for programming errors (the middle error tier of docs/design.md §11).
///
/// QUADFTC_ASSERT(cond) is active unless NDEBUG or QUADFTC_DISABLE_ASSERTS is defined
/// (QUADFTC_ENABLE_ASSERTS forces it on). A failed check calls the handler installed with
/// quadftc::set_assert_handler, or std::abort() when none is installed. Bad data in flight
/// never reaches an assert: it is handled in-band and reported through quadftc::Status.

#include <cstdlib>

namespace quadftc {

/// Called with the failed expression, file and line. It should not return; if it does,
/// execution continues past the check.
using AssertHandler = void (*)(const char* expression, const char* file, int line);

namespace detail {
inline AssertHandler& assert_handler_slot() noexcept {
  static AssertHandler handler = nullptr;
  return handler;
}
inline void assert_failed(const char* expression, const char* file, int line) noexcept {
  if (AssertHandler h = assert_handler_slot()) {
    h(expression, file, line);
    return;
  }
  std::abort();
}
}  // namespace detail

/// Install a handler for failed contract checks (nullptr restores std::abort).
inline void set_assert_handler(AssertHandler handler) noexcept { detail::assert_handler_slot() = handler; }

}  // namespace quadftc

#if defined(QUADFTC_ENABLE_ASSERTS) || !(defined(NDEBUG) || defined(QUADFTC_DISABLE_ASSERTS))
#define QUADFTC_ASSERT(cond) \
  ((cond) ? static_cast<void>(0) : ::quadftc::detail::assert_failed(#cond, __FILE__, __LINE__))
#else
#define QUADFTC_ASSERT(cond) static_cast<void>(0)
#endif
