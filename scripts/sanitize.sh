#!/usr/bin/env bash
# Run-time checks of the whole test suite:
#   1. the `ci-asan` workflow (configure, build, ctest of the asan presets): clang++,
#      AddressSanitizer + UndefinedBehaviorSanitizer with
#      -fno-sanitize-recover=all, every ctest (a single report fails the run);
#   2. valgrind memcheck over one test binary and the quadftc-identify tool of a plain
#      (unsanitised) Debug build.
#
# Usage: scripts/sanitize.sh [--asan-only | --valgrind-only] [-j N]
# Environment: QUADFTC_VALGRIND_TEST  test target run under valgrind (default test_quaternion)
# Installs nothing; exits non-zero when a tool is missing or any check fails.
set -euo pipefail

cd "$(dirname "$0")/.."

jobs=2
run_asan=1
run_valgrind=1
while [[ $# -gt 0 ]]; do
  case "$1" in
    --asan-only) run_valgrind=0 ;;
    --valgrind-only) run_asan=0 ;;
    -j) jobs="$2"; shift ;;
    -h|--help) sed -n '2,10p' "$0"; exit 0 ;;
    *) echo "sanitize.sh: unknown argument '$1'" >&2; exit 2 ;;
  esac
  shift
done

missing=()
for tool in cmake ctest; do command -v "$tool" >/dev/null || missing+=("$tool"); done
if [[ $run_asan -eq 1 ]]; then command -v clang++ >/dev/null || missing+=("clang++ (with libclang-rt sanitizer runtimes)"); fi
if [[ $run_valgrind -eq 1 ]]; then command -v valgrind >/dev/null || missing+=("valgrind"); fi
if [[ ${#missing[@]} -gt 0 ]]; then
  echo "sanitize.sh: missing: ${missing[*]}" >&2
  exit 3
fi

if [[ $run_asan -eq 1 ]]; then
  echo "== ASan + UBSan (preset asan)"
  CMAKE_BUILD_PARALLEL_LEVEL=$jobs CTEST_PARALLEL_LEVEL=$jobs cmake --workflow --preset ci-asan
fi

if [[ $run_valgrind -eq 1 ]]; then
  target="${QUADFTC_VALGRIND_TEST:-test_quaternion}"
  echo "== valgrind memcheck over $target"
  cmake -S . -B build/valgrind -DCMAKE_BUILD_TYPE=Debug \
    -DQUADFTC_BUILD_BENCHMARKS=OFF -DQUADFTC_BUILD_EXAMPLES=OFF >/dev/null
  cmake --build build/valgrind -j "$jobs" --target "$target" quadftc-identify
  memcheck=(valgrind --tool=memcheck --error-exitcode=1 --leak-check=full
    --errors-for-leak-kinds=definite,indirect --track-origins=yes --quiet)
  "${memcheck[@]}" "build/valgrind/tests/$target" --gtest_brief=1
  # A desktop tool, whose CSV reader, fits and JSON writer live on the heap.
  echo "== valgrind memcheck over quadftc-identify"
  "${memcheck[@]}" build/valgrind/tools/identify/quadftc-identify \
    tools/identify/testdata/exact_steps.csv --json build/valgrind/identify.json >/dev/null
fi

echo "sanitize.sh: all checks passed"
