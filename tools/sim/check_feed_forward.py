#!/usr/bin/env python3
"""The campaign's 10 deg roll manoeuvre (manoeuvres/roll-ramp.json, no fault) with the
setpoint's reference feed-forward (the default) and with --no-feed-forward. Regulating to the
moving q_d lags it by about omega_d / d (docs/theory.md section 2, "Reference feed-forward"),
so without the rates the law's own error (the filter's attitude to q_d,
rms_tilt_estimate_deg) must be several times larger, and the true error larger too.
With AIDED_DIR (the same run with --aided-attitude: the filter gets the plant's true
acceleration, docs/theory.md section 12) the true error must also fall, to below half the
unaided one: what is left without aiding is the filter reading the sideways acceleration as
tilt. Usage: check_feed_forward.py FF_DIR NO_FF_DIR [AIDED_DIR]"""
import json
import sys

ff, no_ff = (json.load(open(d + "/metrics.json")) for d in sys.argv[1:3])
bad = []
if ff.get("reference_feed_forward") is not True:
    bad.append("default run: reference_feed_forward %r, expected true" % ff.get("reference_feed_forward"))
if no_ff.get("reference_feed_forward") is not False:
    bad.append("--no-feed-forward run: reference_feed_forward %r, expected false" % no_ff.get("reference_feed_forward"))
est_f, est_n = ff["rms_tilt_estimate_deg"], no_ff["rms_tilt_estimate_deg"]
true_f, true_n = ff["rms_tilt_deg"], no_ff["rms_tilt_deg"]
if not est_f < 0.25 * est_n:
    bad.append("estimate-to-setpoint rms %.3f deg with the feed-forward, %.3f without: expected < 1/4" % (est_f, est_n))
if not true_f < true_n:
    bad.append("true rms %.3f deg with the feed-forward, %.3f without: expected smaller" % (true_f, true_n))
if ff.get("diverged") or no_ff.get("diverged"):
    bad.append("a run diverged")
if len(sys.argv) > 3:
    aided = json.load(open(sys.argv[3] + "/metrics.json"))
    if aided.get("aided_attitude") is not True or ff.get("aided_attitude") is not False:
        bad.append("aided_attitude flags %r / %r, expected true / false" % (aided.get("aided_attitude"),
                                                                             ff.get("aided_attitude")))
    true_a = aided["rms_tilt_deg"]
    print("check_feed_forward: true rms to q_d %.3f deg aided, %.3f deg unaided" % (true_a, true_f))
    if not true_a < 0.5 * true_f:
        bad.append("aided true rms %.3f deg, unaided %.3f: expected below half" % (true_a, true_f))
for b in bad:
    print("check_feed_forward: " + b)
print("check_feed_forward: rms to q_d of the estimate %.3f / %.3f deg, of the true attitude %.3f / %.3f deg "
      "(with / without)" % (est_f, est_n, true_f, true_n))
sys.exit(1 if bad else 0)
