#!/usr/bin/env python3
"""Checks of the Cortex-M7 images, run as ctest tests of the m7 preset (tests/m7/CMakeLists.txt).

Subcommands (each exits 0 on pass, 1 on a failed check, 2 on a usage or tool error):
  run       run a command (QEMU), keep its standard output in a file, pass its exit status on
  symbols   proof 1: no heap, exceptions, double-precision helpers or printf in the images,
            after showing that the check catches a canary that breaks every promise
  headers   proof 2: every public header compiled alone for the M7 (or is marked host-only)
  strict    proof 3: every M7 unit built with the strict warning set as errors and one -O level
  gate      instruction counts, code bytes and state bytes of every kernel against the
            committed baseline (+3 %) and the budgets (benchmarks/m7/budgets.json)
  trace     run the trace image, split the executed-instruction trace per kernel (awk)
  exp1      the closed-loop exp1 metrics of the emulated M7 and of the host agree
  firmware  the STM32F722 image and its .bin exist; prints the section sizes
Python standard library only.
"""

import argparse
import json
import os
import re
import subprocess
import sys
import tempfile

FORBIDDEN = {
    "heap": r"^(malloc|free|calloc|realloc|_malloc_r|_free_r|_calloc_r|_realloc_r|_Znw[jm].*|_Zna[jm].*|"
    r"_ZdlPv.*|_ZdaPv.*)$",
    "exceptions": r"^(__cxa_throw|__cxa_allocate_exception|__cxa_begin_catch|__cxa_rethrow|__gxx_personality_v0|"
    r"__aeabi_unwind_cpp_pr[0-2]|_Unwind_.*|__cxa_end_cleanup)$",
    "double": r"^(__aeabi_d.*|__aeabi_[ilu]2d|__aeabi_l2d|__aeabi_ul2d|__aeabi_f2d|__aeabi_d2f|"
    r"__(add|sub|mul|div)df3|__extendsfdf2|__truncdfsf2|__float(un)?[sd]idf|__fix(uns)?dfsi|"
    r"__(eq|ne|lt|le|gt|ge|un)df2)$",
    "printf": r"^(_?_?[a-z]*printf(_r)?|_v?[a-z]*printf_r|_printf_(i|float|common)|puts|_puts_r)$",
}

CANARY = r"""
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
"""

METRICS = ("instructions_per_call", "worst_call_instructions", "text_bytes", "state_bytes")
# The worst call is read in whole SysTick ticks (benchmarks/m7/bench_main.cpp): one tick more
# than the baseline is the measurement's resolution, not a regression.
SLACK = {"worst_call_instructions": 40}


def fail(message):
    print("m7: FAIL: " + message, file=sys.stderr)
    sys.exit(1)


def read_jsonl(path, key):
    """Records of a JSON-lines file that have `key`, by that key's value."""
    out = {}
    with open(path, encoding="utf-8") as f:
        for line in f:
            line = line.strip()
            if not line.startswith("{"):
                continue
            record = json.loads(line)
            if key in record:
                out[record[key]] = record
    return out


def cmd_run(args):
    with open(args.out, "w", encoding="utf-8") as out:
        proc = subprocess.run(args.command, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                              timeout=args.timeout, check=False)
        out.write(proc.stdout)
    sys.stdout.write(proc.stdout)
    return proc.returncode


def image_report(nm, objdump, elf):
    """One line per broken promise of one image; empty when clean."""
    syms = subprocess.run([nm, elf], stdout=subprocess.PIPE, text=True, check=True).stdout
    names = sorted({line.split()[-1] for line in syms.splitlines() if line.split()})
    lines = []
    for kind, pattern in FORBIDDEN.items():
        hits = [s for s in names if re.match(pattern, s)]
        if hits:
            lines.append(f"{os.path.basename(elf)}: {kind}: {' '.join(hits)}")
    sections = subprocess.run([objdump, "-h", elf], stdout=subprocess.PIPE, text=True, check=True).stdout
    if re.search(r"^\s*\d+\s+(\.gcc_except_table|\.eh_frame)", sections, re.M):
        lines.append(f"{os.path.basename(elf)}: exceptions: exception tables present")
    return lines


def cmd_symbols(args):
    with tempfile.TemporaryDirectory() as work:
        src = os.path.join(work, "canary.cpp")
        elf = os.path.join(work, "canary.elf")
        with open(src, "w", encoding="utf-8") as f:
            f.write(CANARY)
        build = subprocess.run([args.cxx, "-mcpu=cortex-m7", "-mthumb", "-mfpu=fpv5-sp-d16", "-mfloat-abi=hard", "-O2",
                                "-specs=nano.specs", "-specs=nosys.specs", src, "-o", elf],
                               stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, check=False)
        if build.returncode != 0:
            print(build.stdout)
            fail("could not build the proof canary")
        canary = "\n".join(image_report(args.nm, args.objdump, elf))
        for kind in FORBIDDEN:
            if f": {kind}:" not in canary:
                fail(f"the {kind} check does not catch the canary")
    print("m7: proof checker catches the canary (heap, exceptions, double, printf)")
    report = []
    for image in args.images:
        if not os.path.exists(image):
            fail(f"image {image} missing")
        report += image_report(args.nm, args.objdump, image)
    if report:
        print("\n".join(report))
        fail("a float M7 image links something it must not")
    print(f"m7: proof 1 ok: {len(args.images)} images link no heap, exceptions, double helpers or printf")
    return 0


def cmd_headers(args):
    headers, host_only = [], []
    for root, _, files in os.walk(os.path.join(args.include_dir, "quadftc")):
        for name in files:
            if not name.endswith(".hpp"):
                continue
            path = os.path.join(root, name)
            headers.append(path)
            with open(path, encoding="utf-8") as f:
                if "quadftc: host-only" in f.read(4000):
                    host_only.append(os.path.relpath(path, args.include_dir))
    objects = [o for o in args.objects if o]
    missing = [o for o in objects if not os.path.exists(o)]
    if missing:
        fail(f"proof 2: header objects not built: {' '.join(missing)}")
    if len(objects) + len(host_only) != len(headers):
        fail(f"proof 2: {len(objects)} of {len(headers)} headers compiled for the M7 "
             f"({len(host_only)} host-only: {' '.join(host_only)})")
    note = f" (host-only: {' '.join(sorted(host_only))})" if host_only else ""
    print(f"m7: proof 2 ok: {len(objects)} public headers compile alone for the M7{note}")
    return 0


def cmd_strict(args):
    with open(args.compile_commands, encoding="utf-8") as f:
        units = json.load(f)
    m7 = []
    for unit in units:
        command = unit.get("command") or " ".join(unit.get("arguments", []))
        if "arm-none-eabi-g++" in command:
            m7.append((unit.get("file", "?"), command.split()))
    if not m7:
        fail("proof 3: no M7 translation unit in compile_commands.json")
    bad = []
    for path, words in m7:
        levels = sorted({w for w in words if re.fullmatch(r"-O[0-9sgz]*", w)})
        strict = "-Wdouble-promotion" in words and "-Werror" in words
        if levels != [args.opt] or not strict:
            bad.append(f"{path}: optimisation {' '.join(levels) or 'none'}, strict {strict}")
    if bad:
        print("\n".join(bad))
        fail(f"proof 3: {len(bad)} of {len(m7)} M7 units not built with {args.opt} and -Wdouble-promotion -Werror")
    print(f"m7: proof 3 ok: all {len(m7)} M7 translation units built with {args.opt}, -Wdouble-promotion -Werror")
    return 0


def cmd_gate(args):
    bench = read_jsonl(args.bench, "kernel")
    if not bench:
        fail(f"no kernel lines in {args.bench}")
    if args.write_baseline:
        data = {"note": "M7 kernel costs the regression gate compares against (tests/m7/m7_check.py gate); "
                        "regenerate with --write-baseline after an intended change and commit it.",
                "kernels": {k: {m: bench[k].get(m, 0) for m in METRICS} for k in sorted(bench)}}
        with open(args.baseline, "w", encoding="utf-8") as f:
            json.dump(data, f, indent=2)
            f.write("\n")
        print(f"m7: wrote {args.baseline} ({len(bench)} kernels)")
        return 0
    with open(args.baseline, encoding="utf-8") as f:
        baseline = json.load(f)["kernels"]
    with open(args.budgets, encoding="utf-8") as f:
        budgets = json.load(f)
    tolerance = float(budgets.get("tolerance_percent", 3.0))
    failures = []
    print(f"{'kernel':<24} {'metric':<22} {'value':>8} {'baseline':>9} {'limit':>8} {'budget':>8} {'target':>8}  verdict")
    for kernel in sorted(set(bench) | set(baseline)):
        if kernel not in bench:
            failures.append(f"{kernel}: in the baseline but not measured (renamed or removed?)")
            continue
        if kernel not in baseline:
            failures.append(f"{kernel}: no baseline (add it: m7_check.py gate --write-baseline)")
            continue
        spec = budgets.get("kernels", {}).get(kernel, {})
        for metric in METRICS:
            value = int(bench[kernel].get(metric, 0))
            base = int(baseline[kernel].get(metric, 0))
            limit = int(base * (1.0 + tolerance / 100.0)) + SLACK.get(metric, 0)
            budget = spec.get("budget", {}).get(metric)
            target = spec.get("target", {}).get(metric)
            waiver = spec.get("waived", {}).get(metric)
            verdict = []
            if value > limit:
                verdict.append(f"FAIL +{100.0 * (value - base) / base if base else float('inf'):.1f} % over baseline")
                slack = f" + {SLACK[metric]}" if metric in SLACK else ""
                failures.append(f"{kernel} {metric}: {value} > baseline {base} + {tolerance:g} %{slack} = {limit}")
            if budget is not None and value > budget:
                if waiver:
                    # A known, documented miss: printed on every run, never silent; the
                    # baseline check above still stops it from growing.
                    verdict.append(f"OVER BUDGET by {value - budget}, waived: {waiver}")
                else:
                    verdict.append("FAIL over budget")
                    failures.append(f"{kernel} {metric}: {value} > budget {budget}")
            if target is not None:
                verdict.append("target met" if value <= target else f"target missed by {value - target}")
            if value < base:
                verdict.append(f"below baseline by {base - value}: commit a new baseline")
            print(f"{kernel:<24} {metric:<22} {value:>8} {base:>9} {limit:>8} {budget if budget is not None else '-':>8} "
                  f"{target if target is not None else '-':>8}  {'; '.join(verdict) or 'ok'}")
    if failures:
        print("\n".join(failures))
        fail(f"{len(failures)} kernel cost(s) over baseline + {tolerance:g} % or budget")
    print(f"m7: gate ok: {len(bench)} kernels within baseline + {tolerance:g} % and their budgets")
    return 0


def cmd_trace(args):
    log = args.out + ".log"
    names = args.out + ".names"
    with open(names, "w", encoding="utf-8") as out:
        proc = subprocess.run(args.qemu + ["-d", "in_asm,exec,nochain", "-D", log, "-kernel", args.elf],
                              stdout=out, stderr=subprocess.STDOUT, timeout=600, check=False)
    if proc.returncode != 0:
        fail("trace image failed under QEMU")
    syms = subprocess.run([args.nm, args.elf], stdout=subprocess.PIPE, text=True, check=True).stdout
    marker = next((line.split()[0] for line in syms.splitlines() if line.split()[-1:] == ["trace_marker"]), None)
    if marker is None:
        fail("trace_marker not found in the trace image")
    with open(args.out, "w", encoding="utf-8") as out:
        subprocess.run(["awk", "-v", f"marker={marker}", "-v", f"names={names}", "-f", args.awk, log], stdout=out,
                       check=True)
    os.remove(log)
    with open(args.out, encoding="utf-8") as f:
        sys.stdout.write(f.read())
    return 0


def flatten(obj, prefix=""):
    if isinstance(obj, dict):
        for k, v in obj.items():
            yield from flatten(v, f"{prefix}{k}")
    elif isinstance(obj, list):
        for i, v in enumerate(obj):
            yield from flatten(v, f"{prefix}[{i}]")
    else:
        yield prefix, obj


def cmd_exp1(args):
    """Same fields; strings, booleans and nulls equal; numbers within 2e-3 + 1e-3 |host|: the two
    float builds differ in rounding only (the M7 contracts a*b+c into VFMA, the x86-64 build has
    no FMA), so the runs drift apart slowly, and a recovery time may be one 1 ms step apart."""
    with open(args.m7, encoding="utf-8") as f:
        m7 = json.load(f)
    with open(args.host, encoding="utf-8") as f:
        host = json.load(f)
    m7.pop("platform", None)
    host.pop("platform", None)
    a, b = list(flatten(m7)), list(flatten(host))
    if [k for k, _ in a] != [k for k, _ in b]:
        fail(f"field lists differ: {[k for k, _ in a]} vs {[k for k, _ in b]}")
    bad = []
    for (key, x), (_, y) in zip(a, b):
        numeric = isinstance(x, (int, float)) and not isinstance(x, bool)
        if numeric and isinstance(y, (int, float)) and not isinstance(y, bool):
            if abs(x - y) > 2e-3 + 1e-3 * abs(y):
                bad.append(f"{key}: m7 {x} host {y} (|diff| {abs(x - y):g})")
        elif x != y:
            bad.append(f"{key}: m7 {x} host {y}")
    if bad:
        print("\n".join(bad))
        fail("emulated-M7 and host exp1 metrics disagree beyond float tolerance")
    print(f"m7: exp1 on the emulated M7 matches the host run ({len(a)} fields within 2e-3 + 1e-3 |host|)")
    return 0


def cmd_firmware(args):
    if not os.path.exists(args.elf):
        fail(f"STM32F722 firmware {args.elf} not built")
    binary = os.path.splitext(args.elf)[0] + ".bin"
    if not os.path.exists(binary):
        fail(f"firmware image {binary} missing")
    print(subprocess.run([args.size, "-A", args.elf], stdout=subprocess.PIPE, text=True, check=True).stdout)
    print(subprocess.run([args.size, args.elf], stdout=subprocess.PIPE, text=True, check=True).stdout)
    # The .bin spans every loaded section from the vector table on: what the image takes in flash.
    name = os.path.basename(args.elf)
    flash = os.path.getsize(binary)
    control, libm = control_code_bytes(args.nm, args.elf, os.path.splitext(args.elf)[0] + ".map")
    print(f"m7: {name} takes {flash} B of flash; control code {control + libm} B "
          f"(quadftc, Eigen and flight_control functions and tables {control} B, libm {libm} B)")
    if args.max_control_flash is not None and control + libm > args.max_control_flash:
        fail(f"{name}: control code {control + libm} B, above the {args.max_control_flash} B limit")
    return 0


def control_code_bytes(nm, elf, map_path):
    """Bytes of the control code in an image: every defined function or read-only table whose
    qualified name is in quadftc::, Eigen:: or flight_control:: (the library, its Eigen
    kernels and the firmware's control step), and the libm members the map file shows linked."""
    out = subprocess.run([nm, "-S", "-C", "--defined-only", elf], stdout=subprocess.PIPE, text=True,
                         check=True).stdout
    control, seen = 0, set()
    for line in out.splitlines():
        parts = line.split(" ", 3)
        if len(parts) != 4 or parts[2] not in "tTwWrR" or (parts[0], parts[3]) in seen:
            continue
        seen.add((parts[0], parts[3]))
        qualified = parts[3].split("(")[0]
        if any(ns in qualified for ns in ("quadftc::", "Eigen::", "flight_control::")):
            control += int(parts[1], 16)
    libm, in_map, pending = 0, False, None
    entry = re.compile(r"^\s(\.\S+)?\s+0x([0-9a-f]+)\s+0x([0-9a-f]+)\s+(\S+)")
    with open(map_path, encoding="utf-8", errors="replace") as f:
        for line in f:
            if line.startswith("Linker script and memory map"):
                in_map = True
            if not in_map:
                continue
            alone = re.match(r"^\s(\.\S+)\s*$", line)
            if alone:
                pending = alone.group(1)
                continue
            m = entry.match(line)
            if m:
                section = m.group(1) or pending
                pending = None
                if section and section.startswith((".text", ".rodata")) and "libm.a(" in m.group(4):
                    libm += int(m.group(3), 16)
    return control, libm


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="what", required=True)
    p = sub.add_parser("run")
    p.add_argument("--out", required=True)
    p.add_argument("--timeout", type=float, default=600.0)
    p.add_argument("command", nargs=argparse.REMAINDER)
    p = sub.add_parser("symbols")
    p.add_argument("--nm", required=True)
    p.add_argument("--objdump", required=True)
    p.add_argument("--cxx", required=True)
    p.add_argument("images", nargs="+")
    p = sub.add_parser("headers")
    p.add_argument("--include-dir", required=True)
    p.add_argument("objects", nargs="*")
    p = sub.add_parser("strict")
    p.add_argument("--compile-commands", required=True)
    p.add_argument("--opt", required=True)
    p = sub.add_parser("gate")
    p.add_argument("--bench", required=True)
    p.add_argument("--baseline", required=True)
    p.add_argument("--budgets", required=True)
    p.add_argument("--write-baseline", action="store_true")
    p = sub.add_parser("trace")
    p.add_argument("--elf", required=True)
    p.add_argument("--nm", required=True)
    p.add_argument("--awk", required=True)
    p.add_argument("--out", required=True)
    p.add_argument("qemu", nargs=argparse.REMAINDER)
    p = sub.add_parser("exp1")
    p.add_argument("m7")
    p.add_argument("host")
    p = sub.add_parser("firmware")
    p.add_argument("--size", required=True)
    p.add_argument("--nm", required=True)
    p.add_argument("--max-control-flash", type=int, default=None,
                   help="fail when the control code takes more than this many bytes of flash")
    p.add_argument("elf")
    args = parser.parse_args()
    for attr in ("command", "qemu"):
        value = getattr(args, attr, None)
        if value and value[0] == "--":
            setattr(args, attr, value[1:])
    handlers = {"run": cmd_run, "symbols": cmd_symbols, "headers": cmd_headers, "strict": cmd_strict,
                "gate": cmd_gate, "trace": cmd_trace, "exp1": cmd_exp1, "firmware": cmd_firmware}
    return handlers[args.what](args)


if __name__ == "__main__":
    sys.exit(main())
