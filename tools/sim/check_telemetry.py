#!/usr/bin/env python3
"""Rotor 1's motor at sqrt(0.8) of its commanded speed from 5 s (--fault-site motor: the same
wrench per squared command as alpha = beta = 0.8), altitude hold, with --esc-telemetry
(docs/theory.md section 11.10). The telemetry shows the speed loss; the fault estimator must
still report rotor 1 alone as a loss of the command's effectiveness: theta within 0.03 of 0.2
at the end, detected after the fault, no healthy rotor ever detected, and the report's speed
ratio 0.8 +- 0.03 on rotor 1 and 1 +- 0.03 on the others. The run without telemetry is
printed beside it, not judged. With a third argument "dshot" the telemetry run must be the one
with the DShot resolution, one step of delay and 5 % of the replies lost (metrics.json
"telemetry"); without it, ideal telemetry.
Usage: check_telemetry.py TELEMETRY_DIR MODEL_DIR [dshot]"""
import json
import sys

tel, model = (json.load(open(d + "/metrics.json")) for d in sys.argv[1:3])
bad = []
if tel.get("fault_site") != "motor" or model.get("fault_site") != "motor":
    bad.append("fault_site %r / %r, expected motor / motor" % (tel.get("fault_site"), model.get("fault_site")))
if tel.get("esc_telemetry") is not True or model.get("esc_telemetry") is not False:
    bad.append("esc_telemetry flags %r / %r, expected true / false" % (tel.get("esc_telemetry"),
                                                                    model.get("esc_telemetry")))
want_model = sys.argv[3] if len(sys.argv) > 3 else "ideal"
t = tel.get("telemetry", {})
want = {"model": want_model, "delay_steps": 1 if want_model == "dshot" else 0,
        "drop_probability": 0.05 if want_model == "dshot" else 0.0}
for key, value in want.items():
    got = t.get(key)
    if got is None or (abs(got - value) > 1e-9 if isinstance(value, float) else got != value):
        bad.append("telemetry %s %r, expected %r" % (key, got, value))
for name, m in (("telemetry", tel), ("motor model", model)):
    f = m["fault_report"]
    print("check_telemetry: %s: theta %s, detect times %s" % (
        name, ", ".join("%.3f" % t for t in f["theta"]),
        ", ".join("-" if t is None else "%.3f" % t for t in f["detect_time_s"])))
f = tel["fault_report"]
fault_time = tel["fault_time_s"]
if abs(f["theta"][0] - 0.2) > 0.03:
    bad.append("rotor 1 theta %.3f, expected 0.2 +- 0.03" % f["theta"][0])
if f["detect_time_s"][0] is None or f["detect_time_s"][0] < fault_time:
    bad.append("rotor 1 detection time %r, expected after the fault at %.1f s" % (f["detect_time_s"][0], fault_time))
for s in range(1, 4):
    if f["detect_time_s"][s] is not None:
        bad.append("healthy rotor %d detected at %.3f s" % (s + 1, f["detect_time_s"][s]))
    if f["theta"][s] > 0.03:
        bad.append("healthy rotor %d theta %.3f > 0.03" % (s + 1, f["theta"][s]))
for s, want in enumerate((0.8, 1.0, 1.0, 1.0)):
    if abs(f["speed_ratio"][s] - want) > 0.03:
        bad.append("rotor %d speed ratio %.3f, expected %.1f +- 0.03" % (s + 1, f["speed_ratio"][s], want))
if tel.get("diverged") or tel.get("crashed"):
    bad.append("the telemetry run diverged or crashed")
for b in bad:
    print("check_telemetry: " + b)
sys.exit(1 if bad else 0)
