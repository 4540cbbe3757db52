#!/usr/bin/env bash
# Installs the Debian 12 packages a quadftc job needs. Usage: scripts/deps.sh GROUP...
#   core  — compilers, CMake, Eigen, GoogleTest, Google Benchmark, CLI11, nlohmann-json (desktop tools)
#   plot  — matplotlib for the demo's figures
#   m7    — the Cortex-M7 cross toolchain and QEMU
#   check — clang tools, cppcheck, valgrind for the reliability checks
# As root it runs apt-get; otherwise it prints the exact command and exits 1.
set -euo pipefail

declare -A groups=(
  [core]="cmake g++ make libeigen3-dev libgtest-dev libbenchmark-dev libcli11-dev nlohmann-json3-dev"
  [plot]="python3 python3-matplotlib"
  [m7]="gcc-arm-none-eabi libnewlib-arm-none-eabi libstdc++-arm-none-eabi-newlib qemu-system-arm"
  [check]="clang clang-tidy cppcheck valgrind libclang-rt-14-dev"
)

wanted=()
for g in "$@"; do
  [[ -n "${groups[$g]:-}" ]] || { echo "deps.sh: unknown group '$g'" >&2; exit 2; }
  read -r -a pkgs <<<"${groups[$g]}"
  wanted+=("${pkgs[@]}")
done

missing=()
for p in "${wanted[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
[[ ${#missing[@]} -eq 0 ]] && exit 0

if [[ $(id -u) -eq 0 ]]; then
  echo "deps.sh: installing ${missing[*]}"
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq
  apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
else
  echo "deps.sh: missing packages. Run:"
  echo "  sudo apt-get update && sudo apt-get install -y ${missing[*]}"
  exit 1
fi
