#!/usr/bin/env bash
# Cortex-M7 stage: configure and build the m7 preset, then run its ctest tests (tests/m7:
# embedded proofs, QEMU benchmarks and the regression gate against
# benchmarks/m7/baseline.json and budgets.json, the traced cycle estimate, the closed loop on
# the emulated M7 against the host, the firmware image). Exits non-zero on any failure.
#
#   scripts/m7.sh              -O2, the measured configuration
#   scripts/m7.sh --all-opt    also the m7-os (-Os) and m7-o3 (-O3) presets (no gate there)
#
# Results in build/<preset>/m7-results/; `python3 scripts/bench_tables.py` prints the
# docs/benchmarks.md tables from them.
set -euo pipefail
cd "$(dirname "$0")/.."
presets=(m7)
[[ "${1:-}" == "--all-opt" ]] && presets+=(m7-os m7-o3)
jobs=${QUADFTC_JOBS:-2}
for tool in cmake ctest python3 arm-none-eabi-g++ qemu-system-arm; do
  command -v "$tool" >/dev/null 2>&1 || {
    echo "m7: missing $tool (Debian 12: apt-get install cmake python3 gcc-arm-none-eabi" \
      "libnewlib-arm-none-eabi libstdc++-arm-none-eabi-newlib qemu-system-arm)" >&2
    exit 1
  }
done
for preset in "${presets[@]}"; do
  cmake --preset "$preset" >/dev/null
  cmake --build --preset "$preset" -j "$jobs" >/dev/null
  ctest --preset "$preset"
done
