#!/usr/bin/env bash
# Cortex-M7 stage: builds the firmware images with the m7 preset, checks the embedded
# proofs, runs the QEMU benchmarks and the closed loop, and compares the closed loop with
# the host. Exits non-zero on any failure. Installs nothing: it says what is missing.
#
#   scripts/m7.sh                 -O2 (the measured configuration)
#   scripts/m7.sh --all-opt       also builds and measures -Os (m7-os) and -O3 (m7-o3)
#
# Proofs (each one fails the script when broken, and each is first shown to catch a
# deliberately broken canary image):
#   1. the float M7 images link no malloc/free/new/delete, no __cxa_throw, personality
#      routine, unwinder or exception tables, no __aeabi_d* or other double-precision
#      helper, and no printf family;
#   2. every public header under include/quadftc/ compiles alone for the M7
#      (target quadftc_m7_headers; host-only headers carry the marker `quadftc: host-only`);
#   3. -Wdouble-promotion (with the rest of the strict set) is on, as an error, for every
#      M7 translation unit, and they all built.
set -euo pipefail
cd "$(dirname "$0")/.."

all_opt=0
[[ "${1:-}" == "--all-opt" ]] && all_opt=1
jobs=${QUADFTC_JOBS:-2}
out=build/m7-results
mkdir -p "$out"

fail() {
  echo "m7: FAIL: $*" >&2
  exit 1
}

# --- tools ------------------------------------------------------------------------------
missing=()
for tool in cmake arm-none-eabi-g++ arm-none-eabi-nm arm-none-eabi-objdump arm-none-eabi-size \
  arm-none-eabi-objcopy qemu-system-arm awk; do
  command -v "$tool" >/dev/null 2>&1 || missing+=("$tool")
done
if ((${#missing[@]} > 0)); then
  echo "m7: missing tools: ${missing[*]}" >&2
  echo "m7: on Debian 12: apt-get install cmake gcc-arm-none-eabi libnewlib-arm-none-eabi" \
    "libstdc++-arm-none-eabi-newlib qemu-system-arm" >&2
  exit 1
fi
if ! echo 'int main(){}' | arm-none-eabi-g++ -x c++ -mcpu=cortex-m7 -mfpu=fpv5-sp-d16 -mfloat-abi=hard \
  -specs=nano.specs -include new -fsyntax-only - 2>/dev/null; then
  echo "m7: arm-none-eabi-g++ cannot find the C++ library headers" >&2
  echo "m7: on Debian 12: apt-get install libstdc++-arm-none-eabi-newlib libnewlib-arm-none-eabi" >&2
  exit 1
fi

qemu_run() {  # qemu_run <elf> [extra qemu args...]: semihosting output on stdout
  local elf=$1
  shift
  timeout 600 qemu-system-arm -M mps2-an500 -nographic -monitor none -serial none \
    -semihosting-config enable=on,target=native "$@" -kernel "$elf" 2>&1
}

# --- proof 1: forbidden symbols ------------------------------------------------------------
forbidden_heap='^(malloc|free|calloc|realloc|_malloc_r|_free_r|_calloc_r|_realloc_r|_Znw[jm].*|_Zna[jm].*|_ZdlPv.*|_ZdaPv.*)$'
forbidden_exceptions='^(__cxa_throw|__cxa_allocate_exception|__cxa_begin_catch|__cxa_rethrow|__gxx_personality_v0|__aeabi_unwind_cpp_pr[0-2]|_Unwind_.*|__cxa_end_cleanup)$'
forbidden_double='^(__aeabi_d.*|__aeabi_[ilu]2d|__aeabi_l2d|__aeabi_ul2d|__aeabi_f2d|__aeabi_d2f|__(add|sub|mul|div)df3|__extendsfdf2|__truncdfsf2|__float(un)?[sd]idf|__fix(uns)?dfsi|__(eq|ne|lt|le|gt|ge|un)df2)$'
forbidden_printf='^(_?_?[a-z]*printf(_r)?|_v?[a-z]*printf_r|_printf_(i|float|common)|puts|_puts_r)$'

# check_image <elf>: prints one line per broken promise; silent when clean.
check_image() {
  local elf=$1 syms sections
  syms=$(arm-none-eabi-nm "$elf" | awk '{print $NF}' | sort -u)
  local name pattern hits
  for name in heap exceptions double printf; do
    pattern="forbidden_$name"
    hits=$(grep -E "${!pattern}" <<<"$syms" | tr '\n' ' ' || true)
    [[ -n "$hits" ]] && echo "$(basename "$elf"): $name: $hits"
  done
  sections=$(arm-none-eabi-objdump -h "$elf" | awk '{print $2}')
  if grep -qE '^(\.gcc_except_table|\.eh_frame)' <<<"$sections"; then
    echo "$(basename "$elf"): exceptions: exception tables present"
  fi
  return 0
}

# The checker must catch each broken promise: build a canary that breaks all of them.
canary_dir=$(mktemp -d)
trap 'rm -rf "$canary_dir"' EXIT
cat >"$canary_dir/canary.cpp" <<'EOF'
#include <cstdio>
#include <cstdlib>
volatile double d = 1.0;
volatile float f = 2.0f;
int main() {
  d = d / 3.0 + f;                        // double-precision soft-float helpers
  void* p = std::malloc(16);              // heap
  std::printf("%p\n", p);                 // printf family
  if (f > 5.0f) throw 1;                  // exceptions
  std::free(p);
  return 0;
}
EOF
arm-none-eabi-g++ -mcpu=cortex-m7 -mthumb -mfpu=fpv5-sp-d16 -mfloat-abi=hard -O2 -specs=nano.specs \
  -specs=nosys.specs "$canary_dir/canary.cpp" -o "$canary_dir/canary.elf" 2>/dev/null ||
  fail "could not build the proof canary"
canary_report=$(check_image "$canary_dir/canary.elf")
for name in heap exceptions double printf; do
  grep -q ": $name:" <<<"$canary_report" || fail "the $name check does not catch the canary"
done
echo "m7: proof checker catches the canary (heap, exceptions, double, printf)"

# --- build one configuration -------------------------------------------------------------
expected_kernels=(madgwick_imu madgwick_marg nominal_law quat_multiply quat_normalize rotation_matrix
  quaternion_rate error_quaternion integrate_body_rate allocation allocation_lu allocation_generic
  allocation_saturating adaptation rotor_output full_step)
target_of() {  # benchmark targets of issue #5, instructions per call
  case $1 in
    madgwick_imu) echo 150 ;;
    madgwick_marg) echo 300 ;;
    allocation) echo 120 ;;
    full_step) echo 700 ;;
    *) echo "" ;;
  esac
}

build_config() {  # build_config <preset>
  local preset=$1
  echo "m7: building preset $preset"
  cmake --preset "$preset" >"$out/$preset-configure.log" 2>&1 || {
    cat "$out/$preset-configure.log"
    fail "configure $preset"
  }
  cmake --build --preset "$preset" -j "$jobs" >"$out/$preset-build.log" 2>&1 || {
    grep -E "error|warning" "$out/$preset-build.log" | head -40
    fail "build $preset (a warning is an error: strict set incl. -Wdouble-promotion)"
  }
}

check_opt_level() {  # check_opt_level <preset> <-Ox>: every M7 unit compiled with exactly that level
  local db=build/$1/compile_commands.json wrong
  wrong=$(grep '"command": .*arm-none-eabi-g++' "$db" | grep -o -- ' -O[0-9sgz]*' | sort -u | tr -d ' ' |
    grep -vx -- "$2" || true)
  [[ -z "$wrong" ]] || fail "$1: expected $2 only, found ${wrong//$'\n'/ }"
}

run_bench() {  # run_bench <preset>: instruction counts per kernel
  local preset=$1 dir=build/$1/benchmarks/m7
  qemu_run "$dir/quadftc_m7_bench.elf" -icount shift=0 >"$out/$preset-bench.jsonl" ||
    { cat "$out/$preset-bench.jsonl"; fail "$preset benchmark image failed under QEMU"; }
  local k
  for k in "${expected_kernels[@]}"; do
    grep -q "\"kernel\": \"$k\"" "$out/$preset-bench.jsonl" || fail "$preset: kernel $k missing from the output"
  done
}

build_config m7
check_opt_level m7 -O2
build=build/m7
images=("$build"/benchmarks/m7/*.elf "$build"/examples/stm32f722/*.elf)
[[ -e "${images[0]}" ]] || fail "no M7 images were built"

# --- proof 1 on the real images -----------------------------------------------------------
report=""
for elf in "${images[@]}"; do
  [[ -e "$elf" ]] || continue
  report+=$(check_image "$elf")
done
if [[ -n "$report" ]]; then
  echo "$report" >&2
  fail "a float M7 image links something it must not"
fi
echo "m7: proof 1 ok: ${#images[@]} images link no heap, exceptions, double helpers or printf"

# --- proof 2 and 3 -------------------------------------------------------------------------
[[ -d "$build/benchmarks/m7/CMakeFiles/quadftc_m7_headers.dir" ]] || fail "header check target missing"
nheaders=$(find include/quadftc -name '*.hpp' | wc -l)
nobjs=$(find "$build/benchmarks/m7/CMakeFiles/quadftc_m7_headers.dir" -name '*.obj' | wc -l)
host_only=$(grep -l "quadftc: host-only" -r include/quadftc --include='*.hpp' | tr '\n' ' ' || true)
nhost_only=$(wc -w <<<"$host_only")
((nobjs + nhost_only == nheaders)) ||
  fail "proof 2: $nobjs of $nheaders headers compiled for the M7 ($nhost_only host-only: $host_only)"
echo "m7: proof 2 ok: $nobjs public headers compile alone for the M7${host_only:+ (host-only: $host_only)}"
m7_units=$(grep -c '"command": .*arm-none-eabi-g++' "$build/compile_commands.json" || true)
strict_units=$(grep '"command": .*arm-none-eabi-g++' "$build/compile_commands.json" |
  grep -c -- '-Wdouble-promotion.*-Werror' || true)
((m7_units > 0 && strict_units == m7_units)) ||
  fail "proof 3: $strict_units of $m7_units M7 units build with -Wdouble-promotion -Werror"
echo "m7: proof 3 ok: all $m7_units M7 translation units built with -Wdouble-promotion -Werror"

# --- benchmarks -------------------------------------------------------------------------------
run_bench m7
trace_log="$out/m7-trace.log"
qemu_run "$build/benchmarks/m7/quadftc_m7_trace.elf" -d in_asm,exec,nochain -D "$trace_log" \
  >"$out/m7-trace-names.jsonl" || fail "trace image failed under QEMU"
marker=$(arm-none-eabi-nm "$build/benchmarks/m7/quadftc_m7_trace.elf" | awk '$3 == "trace_marker" {print $1}')
[[ -n "$marker" ]] || fail "trace_marker not found in the trace image"
awk -v marker="$marker" -v names="$out/m7-trace-names.jsonl" -f benchmarks/m7/trace_cycles.awk \
  "$trace_log" >"$out/m7-cycles.jsonl" || fail "trace parse"
rm -f "$trace_log"

echo
echo "Emulated Cortex-M7 (QEMU mps2-an500, -icount shift=0), float, -O2; instructions per call"
echo "averaged over 4096 calls on 256 varied inputs; cycles are an ESTIMATE from one traced call"
echo "(traced instructions + 16 per VDIV.F32 + 14 per VSQRT.F32, all else 1 cycle):"
printf '%-24s %12s %10s %10s %10s  %s\n' kernel instructions text_bytes traced est_cycles target
while IFS= read -r line; do
  k=$(sed -E 's/.*"kernel": "([^"]*)".*/\1/' <<<"$line")
  n=$(sed -E 's/.*"instructions_per_call": ([0-9]+).*/\1/' <<<"$line")
  t=$(sed -E 's/.*"text_bytes": ([0-9]+).*/\1/' <<<"$line")
  c=$(grep "\"kernel\": \"$k\"" "$out/m7-cycles.jsonl" || true)
  traced=$(sed -nE 's/.*"traced_instructions": ([0-9-]+).*/\1/p' <<<"$c")
  cyc=$(sed -nE 's/.*"estimated_cycles": ([0-9-]+).*/\1/p' <<<"$c")
  goal=$(target_of "$k")
  verdict=""
  if [[ -n "$goal" ]]; then
    if ((n <= goal)); then verdict="<= $goal met"; else verdict="<= $goal MISSED by $((n - goal))"; fi
  fi
  printf '%-24s %12s %10s %10s %10s  %s\n' "$k" "$n" "$t" "${traced:--}" "${cyc:--}" "$verdict"
done < <(grep '"kernel"' "$out/m7-bench.jsonl")
full_text=$(sed -nE 's/.*"kernel": "full_step".*"text_bytes": ([0-9]+).*/\1/p' "$out/m7-bench.jsonl")
state=$(sed -nE 's/.*"state": "full_step", "bytes": ([0-9]+).*/\1/p' "$out/m7-bench.jsonl")
[[ -n "$full_text" && -n "$state" ]] || fail "full_step size or state line missing"
verdict() {  # verdict <value> <target>
  if (($1 <= $2)); then echo "<= $2 met"; else echo "<= $2 MISSED by $(($1 - $2))"; fi
}
echo "full_step code:  $full_text bytes  (target $(verdict "$full_text" 6144))"
echo "full_step state: $state bytes  (target $(verdict "$state" 256)); $(grep '"state"' "$out/m7-bench.jsonl")"

# --- closed loop on the emulated M7 vs the host -----------------------------------------------
exp1_elf="$build/benchmarks/m7/quadftc_m7_exp1.elf"
if [[ -e "$exp1_elf" ]]; then
  echo
  echo "m7: closed-loop exp1 on the emulated M7"
  qemu_run "$exp1_elf" >"$out/m7-exp1.json" || { cat "$out/m7-exp1.json"; fail "exp1 image failed under QEMU"; }
  cat "$out/m7-exp1.json"
  cmake -S . -B build/m7-host -DCMAKE_BUILD_TYPE=Release -DQUADFTC_BUILD_TESTS=OFF \
    -DQUADFTC_BUILD_EXAMPLES=OFF -DQUADFTC_BUILD_BENCHMARKS=ON -DQUADFTC_INSTALL=OFF \
    -DQUADFTC_WARNINGS_AS_ERRORS=ON >"$out/host-configure.log" 2>&1 || fail "host configure"
  cmake --build build/m7-host -j "$jobs" --target quadftc_exp1_host >"$out/host-build.log" 2>&1 ||
    { tail -20 "$out/host-build.log"; fail "host exp1 build"; }
  build/m7-host/benchmarks/host/quadftc_exp1_host >"$out/host-exp1.json" || fail "host exp1 run"
  echo "m7: closed-loop exp1 on the host (float)"
  cat "$out/host-exp1.json"
  bash benchmarks/m7/compare_exp1.sh "$out/m7-exp1.json" "$out/host-exp1.json" ||
    fail "emulated-M7 and host exp1 metrics disagree beyond float tolerance"
else
  echo "m7: exp1 image not built (attitude_loop.hpp or sim/scenario.hpp missing): closed loop SKIPPED" >&2
  fail "closed loop not available"
fi

# --- STM32F722 firmware ---------------------------------------------------------------------------
fw="$build/examples/stm32f722/quadftc_stm32f722.elf"
if [[ -e "$fw" ]]; then
  echo
  echo "STM32F722 firmware (flash = text + data, RAM = data + bss):"
  arm-none-eabi-size -A "$fw" | awk '$1 ~ /^\.(vectors|text_cold|itcm_text|text|data|bss|stack)$/ {
    printf "  %-12s %8d bytes at 0x%08x\n", $1, $2, $3 }'
  arm-none-eabi-size "$fw"
  [[ -e "${fw%.elf}.bin" ]] || fail "firmware .bin missing"
else
  fail "STM32F722 firmware not built"
fi

# --- other optimisation levels ---------------------------------------------------------------
if ((all_opt)); then
  for preset in m7-os m7-o3; do
    build_config "$preset"
    case $preset in m7-os) check_opt_level "$preset" -Os ;; m7-o3) check_opt_level "$preset" -O3 ;; esac
    run_bench "$preset"
    echo
    echo "$preset: instructions per call, text bytes"
    cat "$out/$preset-bench.jsonl"
  done
fi

echo
echo "m7: all checks passed (results in $out/)"
