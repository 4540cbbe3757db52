#!/usr/bin/env python3
"""Recompute metrics.json from the timeseries.csv the same quadftc-sim run wrote.

Usage: check_metrics.py RUN_DIR [--expect-stable]

The run must have been written with --log-every 1 so every control step is in the CSV.
Tilt and yaw are recomputed here from the logged true quaternion (not from the CSV's own
tilt column), with the definitions of docs/reproduction.md: tilt = angle between body z and the
vertical; rms over [t_af + 2 s, end]; recovery = time until the tilt stays within 2 deg.
--expect-stable also requires: not diverged, finite metrics, estimates inside
[0, theta_max] (the exp1 acceptance ctest).
"""
import csv
import json
import math
import sys


def fail(msg):
    print("check_metrics: FAIL:", msg)
    sys.exit(1)


def close(name, got, want, tol):
    if want is None or got is None:
        if want is not got:
            fail(f"{name}: json {want!r} vs csv {got!r}")
        return
    if abs(got - want) > tol:
        fail(f"{name}: json {want!r} vs csv {got!r} (tol {tol})")
    print(f"  {name:28s} json {want:.6g}  csv {got:.6g}")


def main():
    args = [a for a in sys.argv[1:] if not a.startswith("--")]
    if len(args) != 1:
        print(__doc__)
        sys.exit(2)
    run = args[0]
    stable = "--expect-stable" in sys.argv
    with open(f"{run}/metrics.json") as f:
        m = json.load(f)
    with open(f"{run}/timeseries.csv") as f:
        rows = list(csv.DictReader(f))
    if not rows:
        fail("empty CSV")
    if len(rows) != m["control_steps"]:
        fail(f"CSV has {len(rows)} rows, metrics.json counts {m['control_steps']} steps (use --log-every 1)")

    t_af = m["fault_time_s"]
    t_ref = t_af if t_af is not None else 0.0
    peak = 0.0
    sum_sq = 0.0
    n_rms = 0
    yaw0 = None
    drift = 0.0
    last_out = None  # index of the last sample outside the 2 deg band after t_ref
    sat = 0
    max_tilt = 0.0
    all_finite = True
    for i, r in enumerate(rows):
        t = float(r["t_s"])
        w, x, y, z = (float(r[k]) for k in ("qw", "qx", "qy", "qz"))
        n2 = w * w + x * x + y * y + z * z
        r33 = (w * w - x * x - y * y + z * z) / n2
        if not all(math.isfinite(v) for v in (w, x, y, z, float(r["p_rad_s"]))):
            all_finite = False
            continue
        tilt = math.degrees(math.acos(max(-1.0, min(1.0, r33))))
        max_tilt = max(max_tilt, tilt)
        yaw = math.degrees(math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z)))
        if yaw0 is None:
            yaw0 = yaw
        d = (yaw - yaw0 + 180.0) % 360.0 - 180.0
        drift = max(drift, abs(d))
        if int(r["saturated"]) != 0:
            sat += 1
        if t >= t_ref - 1e-9:
            peak = max(peak, tilt)
            if tilt > 2.0:
                last_out = i
        if t >= t_ref + 2.0 - 1e-9:
            sum_sq += tilt * tilt
            n_rms += 1
    rms = math.sqrt(sum_sq / n_rms) if n_rms else None
    if last_out is None:
        recovery = 0.0
    elif last_out == len(rows) - 1:
        recovery = None
    else:
        recovery = float(rows[last_out + 1]["t_s"]) - t_ref

    print(f"check_metrics: {run} ({len(rows)} rows)")
    # Float runs: tilt from a float quaternion near 0 deg is good to ~1e-3 deg.
    tol = 2e-3 if m.get("scalar") == "float" else 1e-6
    close("peak_tilt_deg_after_fault", peak, m["peak_tilt_deg_after_fault"], tol)
    close("rms_tilt_deg", rms, m["rms_tilt_deg"], tol)
    close("max_abs_yaw_drift_deg", drift, m["max_abs_yaw_drift_deg"], 10 * tol)
    close("recovery_time_s", recovery, m["recovery_time_s"], 1.5e-3)
    # The loop's metric is a ratio of two step counts computed in the loop's scalar: a float
    # quotient is exact to about 6e-8 relative, a double one to about 1e-16.
    close("saturated_fraction", sat / len(rows), m["saturated_fraction"], 1e-6 if m.get("scalar") == "float" else 1e-9)
    last = rows[-1]
    for key in ("theta_rho_hat", "theta_kappa_hat"):
        for s in range(4):
            close(f"{key}[{s}]", float(last[f"{key}{s + 1}"]), m[key][s], 1e-5)
    est = [float(r[f"{k}{s + 1}"]) for r in rows for k in ("theta_rho_hat", "theta_kappa_hat") for s in range(4)]
    close("max_theta_hat", max(est), m["max_theta_hat"], 1e-5)
    diverged_csv = max_tilt > 60.0 or not all_finite
    if diverged_csv != m["diverged"]:
        fail(f"diverged: json {m['diverged']} vs csv {diverged_csv}")

    if stable:
        if m["diverged"]:
            fail("run diverged")
        for key in ("peak_tilt_deg_after_fault", "rms_tilt_deg"):
            if m[key] is None or not math.isfinite(m[key]):
                fail(f"{key} not finite")
        for key in ("theta_rho_hat", "theta_kappa_hat"):
            for v in m[key]:
                if v is None or not (0.0 <= v <= m["theta_max"]):
                    fail(f"{key} = {m[key]} outside [0, {m['theta_max']}]")
    fr = m.get("fault_report")
    if fr is not None:
        # Estimator report: confidences in [0, 1], estimates finite; a rotor detected by the
        # end has a first detection, and no first detection precedes the fault.
        for key in ("confidence", "confidence_drag"):
            for v in fr[key]:
                if v is None or not (0.0 <= v <= 1.0):
                    fail(f"fault_report.{key} = {fr[key]} outside [0, 1]")
        for key in ("theta", "theta_drag"):
            for v in fr[key]:
                if v is None or not math.isfinite(v):
                    fail(f"fault_report.{key} = {fr[key]} not finite")
        t_f = m["fault_time_s"]
        for s in range(4):
            first = fr["first_detect_time_s"][s]
            if fr["detected"][s] and first is None:
                fail(f"fault_report: rotor {s + 1} detected at the end but first_detect_time_s is null")
            if stable and first is not None and t_f is not None and first < t_f:
                fail(f"fault_report: rotor {s + 1} detected at {first} s, before the fault at {t_f} s")
    print("check_metrics: OK")


if __name__ == "__main__":
    main()
