#!/usr/bin/env python3
"""Recompute the metrics of a switching-loop run (quadftc-sim --controller switching) from its CSV.

Usage: check_switching.py RUN_DIR --fault-time T [--lost-rotor N] [--no-crash]
                          [--max-altitude-loss M]

The run must have been written with --log-every 1. Checked against the raw trace, not against
the code that wrote metrics.json:
- altitude_loss_m = largest height lost below the start (10 m) after the fault;
- touched_ground / touchdown_speed_mps = the last row's height <= 0 and its down speed;
- crashed = touched down faster than 2 m/s or with the thrust axis pointing down;
- with --lost-rotor N: detected_rotor == N and the reduced law switched on (CSV column
  "reduced") no later than 50 ms after T; without it: never switched, detected_rotor null;
- --no-crash / --max-altitude-loss: acceptance bounds of the run.
"""
import csv
import json
import math
import sys


def fail(msg):
    print("check_switching: FAIL:", msg)
    sys.exit(1)


def main(argv):
    if len(argv) < 2:
        fail(__doc__)
    run = argv[1]
    args = argv[2:]
    opts = {"--fault-time": None, "--lost-rotor": None, "--max-altitude-loss": None}
    no_crash = False
    i = 0
    while i < len(args):
        if args[i] == "--no-crash":
            no_crash = True
            i += 1
        elif args[i] in opts and i + 1 < len(args):
            opts[args[i]] = float(args[i + 1])
            i += 2
        else:
            fail(f"unknown argument {args[i]!r}")
    if opts["--fault-time"] is None:
        fail("--fault-time is required")
    t_fault = opts["--fault-time"]
    with open(f"{run}/metrics.json") as f:
        m = json.load(f)
    with open(f"{run}/timeseries.csv") as f:
        rows = [{k: float(v) for k, v in r.items()} for r in csv.DictReader(f)]
    if len(rows) < 2:
        fail("CSV has fewer than 2 rows")
    if abs(rows[1]["t_s"] - rows[0]["t_s"] - 1e-3) > 1e-6:
        fail("CSV must be written with --log-every 1")
    height0 = m["height_m"]
    loss = max([height0 - r["height_m"] for r in rows if r["t_s"] >= t_fault] + [0.0])
    if abs(loss - m["altitude_loss_m"]) > 1e-3:
        fail(f"altitude_loss_m: json {m['altitude_loss_m']} vs csv {loss}")
    last = rows[-1]
    touched = last["height_m"] <= 0.0
    if touched != m["touched_ground"]:
        fail(f"touched_ground: json {m['touched_ground']} vs csv {touched}")
    if touched:
        if m["touchdown_speed_mps"] is None or abs(m["touchdown_speed_mps"] - last["vd_mps"]) > 1e-3:
            fail(f"touchdown_speed_mps: json {m['touchdown_speed_mps']} vs csv {last['vd_mps']}")
        crashed = last["vd_mps"] > 2.0 or last["axis_d"] > 0.0
    else:
        if m["touchdown_speed_mps"] is not None:
            fail("touchdown_speed_mps must be null without a touchdown")
        crashed = not all(math.isfinite(v) for v in last.values())
    if crashed != m["crashed"]:
        fail(f"crashed: json {m['crashed']} vs csv {crashed}")
    switched = [r["t_s"] for r in rows if r["reduced"] > 0.5]
    if opts["--lost-rotor"] is not None:
        want = int(opts["--lost-rotor"])
        if m["detected_rotor"] != want:
            fail(f"detected_rotor {m['detected_rotor']}, want {want}")
        if not switched or switched[0] > t_fault + 0.05 + 1e-9 or switched[0] < t_fault:
            fail(f"reduced law on at {switched[:1]}, want within 50 ms after {t_fault}")
    else:
        if m["detected_rotor"] is not None or switched:
            fail(f"no rotor is lost, yet detected_rotor {m['detected_rotor']}, switched at {switched[:1]}")
    if no_crash and (m["crashed"] or m["touched_ground"]):
        fail("the vehicle reached the ground")
    if opts["--max-altitude-loss"] is not None and m["altitude_loss_m"] > opts["--max-altitude-loss"]:
        fail(f"altitude loss {m['altitude_loss_m']:.3f} m > {opts['--max-altitude-loss']} m")
    print(f"check_switching: ok ({len(rows)} rows, altitude loss {loss:.3f} m, touched {touched}, crashed {crashed})")


if __name__ == "__main__":
    main(sys.argv)
