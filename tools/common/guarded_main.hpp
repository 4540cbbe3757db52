// The entry point of every desktop tool: CLI11, nlohmann-json and the standard library
// report errors with exceptions, and none may escape main (an escaped exception ends the
// process through std::terminate, without a message). The tool's body runs inside one
// handler that prints "<tool>: <what>" and returns 1.
#pragma once

#include <cstdio>
#include <exception>

namespace quadftc::cli {

template <typename Body>
int guarded_main(const char* tool, Body&& body) noexcept {
  try {
    return body();
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: %s\n", tool, e.what());
  } catch (...) {
    std::fprintf(stderr, "%s: unknown error\n", tool);
  }
  return 1;
}

}  // namespace quadftc::cli
