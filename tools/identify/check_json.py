#!/usr/bin/env python3
"""ctest check of quadftc-identify --json on testdata/exact_steps.csv.

The log is exact by construction (see testdata/README.md): P_w = 1100..1900 us in 100 us
steps, Omega = 10 P_w - 5000 rpm, thrust = 2e-8 Omega^2 N, torque = -3e-10 Omega^2 N m,
electrical speed = 7 x optical. So the fits must return these coefficients (to rounding),
R^2 = 1 and zero residuals, whatever the speed unit or speed column.

usage: check_json.py TOOL LOG WORK_DIR
"""
import json
import math
import os
import subprocess
import sys

tool, log, work = sys.argv[1:4]
os.makedirs(work, exist_ok=True)
failures = []


def near(name, got, want, rel=1e-9, abs_tol=0.0):
    if not isinstance(got, (int, float)) or not math.isclose(got, want, rel_tol=rel, abs_tol=abs_tol):
        failures.append(f"{name}: got {got!r}, expected {want!r}")


def equal(name, got, want):
    if got != want:
        failures.append(f"{name}: got {got!r}, expected {want!r}")


def run(label, args, to_file=True):
    path = os.path.join(work, label + ".json")
    if os.path.exists(path):
        os.remove(path)
    cmd = [tool, log] + args + ["--json", path if to_file else "-"]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        sys.exit(f"{label}: {' '.join(cmd)} exited {proc.returncode}: {proc.stderr}")
    if to_file:
        if "rho   = " not in proc.stdout:
            failures.append(f"{label}: the text report is missing from stdout with --json FILE")
        with open(path, encoding="utf-8") as f:
            return json.load(f)
    return json.loads(proc.stdout)  # '-': stdout holds the JSON document only


def check(label, doc, unit, per_rpm, source, pole_pairs):
    """per_rpm: the speed unit per rpm (1 for rpm, 2 pi / 60 for rad/s)."""
    u2 = "rpm^2" if unit == "rpm" else "(rad/s)^2"
    equal(f"{label} speed.unit", doc["speed"]["unit"], unit)
    equal(f"{label} speed.source", doc["speed"]["source"], source)
    equal(f"{label} speed.pole_pairs", doc["speed"]["pole_pairs"], pole_pairs)
    near(f"{label} speed.min", doc["speed"]["min"], 6000 * per_rpm)
    near(f"{label} speed.max", doc["speed"]["max"], 14000 * per_rpm)
    equal(f"{label} pulse_us", doc["pulse_us"], {"min": 1100.0, "max": 1900.0})
    equal(f"{label} points", doc["points"], 9)
    near(f"{label} confidence", doc["confidence"], 0.9)
    rho, kappa = doc["thrust_coeff"], doc["torque_coeff"]
    equal(f"{label} thrust_coeff.unit", rho["unit"], "N/" + u2)
    equal(f"{label} torque_coeff.unit", kappa["unit"], "N m/" + u2)
    near(f"{label} rho", rho["value"], 2e-8 / per_rpm**2)
    near(f"{label} kappa", kappa["value"], 3e-10 / per_rpm**2)  # fitted to |torque|
    for name, fit in (("rho", rho), ("kappa", kappa)):
        equal(f"{label} {name}.dof", fit["dof"], 8)
        near(f"{label} {name}.r_squared", fit["r_squared"], 1.0)
        near(f"{label} {name}.rms_residual", fit["rms_residual"], 0.0, abs_tol=1e-12)
    line, inverse = doc["speed_from_pulse"], doc["pulse_from_speed"]
    near(f"{label} speed_from_pulse.slope", line["slope"], 10.0 * per_rpm)
    near(f"{label} speed_from_pulse.intercept", line["intercept"], -5000.0 * per_rpm)
    equal(f"{label} speed_from_pulse.dof", line["dof"], 7)
    near(f"{label} speed_from_pulse.r_squared", line["r_squared"], 1.0)
    near(f"{label} pulse_from_speed.slope", inverse["slope"], 0.1 / per_rpm)  # eq. (35)
    near(f"{label} pulse_from_speed.intercept", inverse["intercept"], 500.0)
    equal(f"{label} pulse_from_speed.units", (inverse["slope_unit"], inverse["intercept_unit"]), ("us/" + unit, "us"))


rad_per_rpm = 2.0 * math.pi / 60.0
check("optical rpm", run("optical_rpm", ["--confidence", "0.9"]), "rpm", 1.0, "optical", 1)
check("optical rad/s", run("optical_rad_s", ["--confidence", "0.9", "--units", "rad/s"], to_file=False),
      "rad/s", rad_per_rpm, "optical", 1)
check("electrical / 7", run("electrical_rpm", ["--confidence", "0.9", "--speed-column", "electrical",
                                               "--pole-pairs", "7"]), "rpm", 1.0, "electrical", 7)

# A bad command line is exit status 2 (CLI11's checks), never a silent default.
for bad in (["--confidence", "1.5"], ["--pole-pairs", "0"], ["--units", "krpm"], ["--json", "-", "--emit-header"]):
    rc = subprocess.run([tool, log] + bad, capture_output=True, text=True).returncode
    equal(f"exit status for {' '.join(bad)}", rc, 2)

if failures:
    print("\n".join(failures))
    sys.exit(1)
print("quadftc-identify --json: all fields as constructed")
