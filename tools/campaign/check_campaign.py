#!/usr/bin/env python3
"""Checks a campaign.json: every record has the documented fields, values are finite where
they must be and consistent with each other (recovery within the run, healthy runs finite,
estimate columns null exactly for the laws that do not estimate), and the top-level
aided_attitude flag (true when the second argument is --aided). Not the issue's targets.
Usage: check_campaign.py CAMPAIGN_JSON [--aided]"""
import json
import math
import os
import sys

REQUIRED = ["scenario", "controller", "mode", "rotor", "alpha", "beta", "shape", "mismatch", "seed", "finite",
            "recovered", "peak_tilt_deg", "rms_tilt_deg", "recovery_time_s", "altitude_loss_m",
            "est_error_faulted", "est_lag_error", "est_error_thrust_0p5s", "est_error_drag_0p5s", "drag_low_confidence_0p5s",
            "max_est_healthy", "detect_time_s", "false_detections"]
ESTIMATING = {"adaptive", "adaptive-gradient", "indi-adaptive", "indi-estimator", "adaptive-independent"}  # rows with estimates (controller_registry.hpp)


def fail(msg):
    print("check_campaign: " + msg)
    sys.exit(1)


def main():
    path = sys.argv[1]
    with open(path) as f:
        doc = json.load(f)
    runs = doc.get("runs")
    if not runs:
        fail("no runs")
    aided = len(sys.argv) > 2 and sys.argv[2] == "--aided"
    if doc.get("aided_attitude") is not aided:
        fail("aided_attitude is %r, expected %r" % (doc.get("aided_attitude"), aided))
    for r in runs:
        name = "run %s (%s, %s)" % (r.get("run"), r.get("scenario"), r.get("controller"))
        for k in REQUIRED:
            if k not in r:
                fail("%s: missing field %s" % (name, k))
        if not 0.0 <= r["alpha"] <= 1.0 or not 0.0 <= r["beta"] <= 1.0:
            fail("%s: alpha/beta out of [0, 1]" % name)
        if r["scenario"] == "healthy" and not (r["finite"] and r["recovered"]):
            fail("%s: the healthy case must stay finite and within the band" % name)
        for k in ("peak_tilt_deg", "rms_tilt_deg", "altitude_loss_m"):
            v = r[k]
            if r["finite"] and (v is None or not math.isfinite(v) or v < 0.0):
                fail("%s: %s must be a finite non-negative number, got %r" % (name, k, v))
        if r["finite"] and r["peak_tilt_deg"] + 1e-9 < r["rms_tilt_deg"]:
            fail("%s: rms tilt above the peak" % name)
        rec = r["recovery_time_s"]
        if r["recovered"]:
            if rec is None or not 0.0 <= rec <= doc["duration_s"]:
                fail("%s: recovery time %r outside [0, duration]" % (name, rec))
        elif rec is not None:
            fail("%s: recovery time given for a run that did not recover" % name)
        est = r["controller"] in ESTIMATING
        if est != (r["max_est_healthy"] is not None):
            fail("%s: max_est_healthy must be given exactly for the estimating laws" % name)
        if est and r["rotor"] >= 1 and r["finite"] and r["est_error_faulted"] is None:
            fail("%s: faulted run without est_error_faulted" % name)
        lag = r["est_lag_error"]
        if (lag is not None) and (not est or r["rotor"] == 0 or not lag >= 0.0):
            fail("%s: est_lag_error must be a non-negative number of a faulted run of an estimating law, got %r" %
                 (name, lag))
        if est and r["rotor"] >= 1 and r["finite"] and lag is None:
            fail("%s: faulted run without est_lag_error" % name)
        parts = (r["est_error_thrust_0p5s"], r["est_error_drag_0p5s"])
        both = r.get("est_error_faulted_0p5s")
        if (both is None) != (None in parts):
            fail("%s: the 0.5 s estimate errors must be given together" % name)
        if both is not None and abs(max(parts) - both) > 1e-9 * max(1.0, both):
            fail("%s: est_error_faulted_0p5s %r is not the larger of its thrust and drag parts %r" % (name, both, parts))
        if r["drag_low_confidence_0p5s"] not in (True, False) or (r["drag_low_confidence_0p5s"] and r["rotor"] == 0):
            fail("%s: drag_low_confidence_0p5s must be a flag, false without a fault" % name)
        if r["rotor"] == 0 and r["detect_time_s"] is not None:
            fail("%s: detection time without a fault" % name)
        if not isinstance(r["false_detections"], int) or r["false_detections"] < 0:
            fail("%s: false_detections must be a count" % name)
        if "series_file" in r and not os.path.isfile(os.path.join(os.path.dirname(path), r["series_file"])):
            fail("%s: series file %s missing" % (name, r["series_file"]))
    print("check_campaign: %d runs OK" % len(runs))


if __name__ == "__main__":
    main()
