#!/usr/bin/env python3
"""A step fault alpha = beta = 0.8 on rotor 1 at the fault time, altitude hold, the fault
estimator corrected on one step in N (--estimator-interval N, docs/theory.md section 11.11):
metrics.json must record N, and the fault report must name rotor 1 alone: theta within 0.03 of
0.2 at the end, detected after the fault, no healthy rotor above 0.03 at the end or ever
detected, and the flight neither diverged nor crashed.
Usage: check_interval.py RUN_DIR N"""
import json
import sys

m = json.load(open(sys.argv[1] + "/metrics.json"))
want = int(sys.argv[2])
bad = []
if m.get("estimator_correction_interval") != want:
    bad.append("estimator_correction_interval %r, expected %d" % (m.get("estimator_correction_interval"), want))
f = m["fault_report"]
print("check_interval: N %r, theta %s, detect times %s" % (
    m.get("estimator_correction_interval"), ", ".join("%.3f" % t for t in f["theta"]),
    ", ".join("-" if t is None else "%.3f" % t for t in f["detect_time_s"])))
if abs(f["theta"][0] - 0.2) > 0.03:
    bad.append("rotor 1 theta %.3f, expected 0.2 +- 0.03" % f["theta"][0])
fault_time = m["fault_time_s"]
if f["detect_time_s"][0] is None or not fault_time <= f["detect_time_s"][0] <= fault_time + 0.1:
    bad.append("rotor 1 detection time %r, expected within 0.1 s of the fault at %.1f s" % (f["detect_time_s"][0],
                                                                                          fault_time))
for s in range(1, 4):
    if f["detect_time_s"][s] is not None:
        bad.append("healthy rotor %d detected at %.3f s" % (s + 1, f["detect_time_s"][s]))
    if f["theta"][s] > 0.03:
        bad.append("healthy rotor %d theta %.3f > 0.03" % (s + 1, f["theta"][s]))
if m.get("diverged") or m.get("crashed"):
    bad.append("the run diverged or crashed")
for b in bad:
    print("check_interval: " + b)
sys.exit(1 if bad else 0)
