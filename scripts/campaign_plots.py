#!/usr/bin/env python3
"""Figures and tables of a quadftc-campaign run (docs/reproduction.md, campaign section).

    python3 scripts/campaign_plots.py DIR [--img docs/img]

Reads DIR/campaign.json (and DIR/series/*.csv when the campaign ran with --series), prints
the per-controller results table and the issue targets as markdown, and writes
campaign_envelope.png (recovered / not over rotor x severity, per controller) and
campaign_estimates.png (estimate of the faulted rotor against the truth over time)."""
import argparse
import csv
import json
import os
import statistics

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def med(values):
    v = [x for x in values if x is not None]
    return statistics.median(v) if v else None


def fmt(x, digits=2):
    return "-" if x is None else ("%.*f" % (digits, x))


def results_table(runs, controllers):
    print("| controller | family | runs | recovered | median rms tilt [deg] | median recovery [s] | median altitude lost [m] |")
    print("|---|---|---:|---:|---:|---:|---:|")
    for fam in ("single-rotor", "attitude-only", "exp1", "exp2", "mismatch", "healthy"):
        for c in controllers:
            rs = [r for r in runs if r["controller"] == c and r["scenario"] == fam]
            if not rs:
                continue
            rec = sum(1 for r in rs if r["recovered"])
            print("| %s | %s | %d | %d (%.0f %%) | %s | %s | %s |" % (
                c, fam, len(rs), rec, 100.0 * rec / len(rs), fmt(med(r["rms_tilt_deg"] for r in rs)),
                fmt(med(r["recovery_time_s"] for r in rs)), fmt(med(r["altitude_loss_m"] for r in rs))))


def key(r):
    return (r["scenario"], r["rotor"], r["severity"], r["split"], r["shape"], r["onset"], r["mismatch"], r["seed"],
            r["mode"])


def targets(runs, law):
    by = {(r["controller"],) + key(r): r for r in runs}
    out = []
    # 1. Single-rotor faults within authority (severity >= 0.75): vs PID and nominal.
    pairs = [(r, by.get(("pid",) + key(r)), by.get(("nominal",) + key(r))) for r in runs
             if r["controller"] == law and r["scenario"] == "single-rotor" and r["severity"] >= 0.75]
    pairs = [p for p in pairs if p[1] is not None]
    if pairs:
        def wins(a, p):
            tie = a["rms_tilt_deg"] is not None and p["rms_tilt_deg"] is not None and \
                a["rms_tilt_deg"] <= 0.1 and p["rms_tilt_deg"] <= 0.1
            rms_ok = tie or (a["rms_tilt_deg"] is not None and p["rms_tilt_deg"] is not None and
                             a["rms_tilt_deg"] <= 0.5 * p["rms_tilt_deg"])
            rec_ok = a["recovery_time_s"] is not None and (p["recovery_time_s"] is None or
                                                           a["recovery_time_s"] <= p["recovery_time_s"])
            alt_ok = a["altitude_loss_m"] is not None and a["altitude_loss_m"] <= p["altitude_loss_m"] + 1e-3
            return rms_ok, rec_ok, alt_ok
        w = [wins(a, p) for a, p, _ in pairs]
        n = len(w)
        out.append(("rms <= 0.5 x PID (single rotor, s >= 0.75)", "%d / %d" % (sum(x[0] for x in w), n)))
        out.append(("recovery <= PID", "%d / %d" % (sum(x[1] for x in w), n)))
        out.append(("altitude loss <= PID", "%d / %d" % (sum(x[2] for x in w), n)))
        out.append(("all three (target >= 95 %)", "%.0f %%" % (100.0 * sum(all(x) for x in w) / n)))
        nom = [(a, q) for a, _, q in pairs if q is not None]
        out.append(("rms <= nominal (target: always)", "%d / %d" % (
            sum(1 for a, q in nom if a["rms_tilt_deg"] is not None and q["rms_tilt_deg"] is not None and
                a["rms_tilt_deg"] <= q["rms_tilt_deg"]), len(nom))))
    for e in ("exp1", "exp2"):
        rs = [r for r in runs if r["controller"] == law and r["scenario"] == e]
        if rs:
            out.append(("%s median rms / recovery (target 0.15 deg / 0.5 s)" % e, "%s deg / %s s" % (
                fmt(med(r["rms_tilt_deg"] for r in rs), 3), fmt(med(r["recovery_time_s"] for r in rs)))))
    st = [r for r in runs if r["controller"] == law and r["scenario"] == "single-rotor" and r["shape"] == "step" and
          r["split"] == "equal"]
    if st:
        out.append(("step, alpha = beta: faulted estimate within 0.03 at onset + 0.5 s", "%d / %d" % (
            sum(1 for r in st if r["est_error_faulted_0p5s"] is not None and r["est_error_faulted_0p5s"] <= 0.03),
            len(st))))
        out.append(("step, alpha = beta: every healthy rotor <= 0.03 all run", "%d / %d (median max %s)" % (
            sum(1 for r in st if r["max_est_healthy"] is not None and r["max_est_healthy"] <= 0.03), len(st),
            fmt(med(r["max_est_healthy"] for r in st), 3))))
    un = [r for r in runs if r["controller"] == law and r["scenario"] == "single-rotor" and r["shape"] == "step" and
          r["split"] in ("thrust", "drag")]
    if un and "est_error_thrust_0p5s" in un[0]:
        out.append(("step, alpha != beta: thrust part within 0.03 at onset + 0.5 s", "%d / %d" % (
            sum(1 for r in un if r["est_error_thrust_0p5s"] is not None and r["est_error_thrust_0p5s"] <= 0.03),
            len(un))))
        out.append(("step, alpha != beta: drag part within 0.05 or low confidence at onset + 0.5 s", "%d / %d" % (
            sum(1 for r in un if (r["est_error_drag_0p5s"] is not None and r["est_error_drag_0p5s"] <= 0.05) or
                r["drag_low_confidence_0p5s"]), len(un))))
        out.append(("step, alpha != beta: every healthy rotor <= 0.03 all run", "%d / %d" % (
            sum(1 for r in un if r["max_est_healthy"] is not None and r["max_est_healthy"] <= 0.03), len(un))))
    for shape, what in (("ramp", "ramp, alpha = beta: tracked with <= 0.5 s lag (within 0.03)"),
                        ("intermittent", "intermittent, alpha = beta: each switch followed within 0.5 s (0.03)")):
        rs = [r for r in runs if r["controller"] == law and r["scenario"] == "single-rotor" and r["shape"] == shape and
              r["split"] == "equal" and "est_lag_error" in r]
        wa = [r for r in rs if r["severity"] >= 0.75]
        if rs:
            ok = lambda group: sum(1 for r in group if r["est_lag_error"] is not None and r["est_lag_error"] <= 0.03)
            out.append((what, "%d / %d within authority (s >= 0.75; worst %s), %d / %d in all" % (
                ok(wa), len(wa), fmt(max((r["est_lag_error"] or 0.0) for r in wa), 3), ok(rs), len(rs))))
    mm = [r for r in runs if r["controller"] == law and r["scenario"] == "mismatch" and r["rotor"] == 0]
    if mm:
        out.append(("no fault, mismatch: estimates <= 0.03 and no detection", "%d / %d (worst %s, %s)" % (
            sum(1 for r in mm if r["max_est_healthy"] is not None and r["max_est_healthy"] <= 0.03 and
                r["false_detections"] == 0), len(mm),
            fmt(max(r["max_est_healthy"] for r in mm if r["max_est_healthy"] is not None), 3),
            max(mm, key=lambda r: r["max_est_healthy"] or 0)["mismatch"])))
    s7 = [r for r in runs if r["controller"] == law and r["scenario"] == "single-rotor" and r["severity"] == 0.7 and
          r["split"] == "equal" and r["shape"] == "step"]
    if s7:
        out.append(("single rotor 0.7: altitude loss <= 1 m", "%d / %d (median %s m)" % (
            sum(1 for r in s7 if r["altitude_loss_m"] is not None and r["altitude_loss_m"] <= 1.0), len(s7),
            fmt(med(r["altitude_loss_m"] for r in s7)))))
    d = [r for r in runs if r["controller"] == law and r["scenario"] == "single-rotor" and r["severity"] <= 0.8 and
         r["shape"] == "step"]
    if d:
        out.append(("detection of >= 20 % loss within 0.1 s, no false alarm", "%d / %d (median %s s)" % (
            sum(1 for r in d if r["detect_time_s"] is not None and r["detect_time_s"] <= 0.1 and
                r["false_detections"] == 0), len(d), fmt(med(r["detect_time_s"] for r in d)))))
    print("\n| target (%s) | measured |" % law)
    print("|---|---|")
    for k, v in out:
        print("| %s | %s |" % (k, v))


def envelope(runs, controllers, path):
    rs = [r for r in runs if r["scenario"] == "single-rotor" and r["shape"] == "step" and r["split"] == "equal"]
    sev = sorted({r["severity"] for r in rs}, reverse=True)
    fig, axes = plt.subplots(1, len(controllers), figsize=(2.6 * len(controllers), 2.6), sharey=True)
    if len(controllers) == 1:
        axes = [axes]
    for ax, c in zip(axes, controllers):
        grid = [[None] * len(sev) for _ in range(4)]
        for i in range(4):
            for j, s in enumerate(sev):
                cell = [r for r in rs if r["controller"] == c and r["rotor"] == i + 1 and r["severity"] == s]
                if cell:
                    grid[i][j] = sum(1 for r in cell if r["recovered"]) / len(cell)
        img = [[float("nan") if v is None else v for v in row] for row in grid]
        ax.imshow(img, cmap="RdYlGn", vmin=0.0, vmax=1.0, aspect="auto")
        ax.set_xticks(range(len(sev)))
        ax.set_xticklabels(["%.2g" % s for s in sev], fontsize=7)
        ax.set_yticks(range(4))
        ax.set_yticklabels(["rotor %d" % (i + 1) for i in range(4)], fontsize=7)
        ax.set_title(c, fontsize=8)
        ax.set_xlabel("alpha = beta", fontsize=7)
    fig.suptitle("recovered (tilt within 1 deg and staying), share of runs: green 1, red 0", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=90)


def estimates(runs, directory, law, path):
    rs = [r for r in runs if r["controller"] == law and "series_file" in r and r["mode"] == "altitude"]
    if not rs:
        return
    fig, axes = plt.subplots(1, len(rs), figsize=(3.0 * len(rs), 2.6), sharey=True)
    if len(rs) == 1:
        axes = [axes]
    for ax, r in zip(axes, rs):
        with open(os.path.join(directory, r["series_file"])) as f:
            rows = list(csv.DictReader(f))
        t = [float(x["t_s"]) for x in rows]
        s = r["rotor"]
        ax.plot(t, [1.0 - float(x["alpha%d" % s]) for x in rows], "k--", lw=1, label="true 1 - alpha")
        ax.plot(t, [float(x["theta_rho_hat%d" % s]) for x in rows], lw=1, label="theta_rho_hat (faulted)")
        ax.plot(t, [float(x["theta_kappa_hat%d" % s]) for x in rows], lw=1, label="theta_kappa_hat (faulted)")
        ax.plot(t, [max(max(float(x["theta_rho_hat%d" % k]), float(x["theta_kappa_hat%d" % k]))
                        for k in range(1, 5) if k != s) for x in rows], lw=1, label="largest healthy")
        ax.set_title("%s, rotor %d, %s" % (r["shape"], s, law), fontsize=8)
        ax.set_xlabel("t [s]", fontsize=7)
        ax.tick_params(labelsize=7)
    axes[0].set_ylabel("fault estimate", fontsize=7)
    axes[0].legend(fontsize=6)
    fig.tight_layout()
    fig.savefig(path, dpi=90)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("dir")
    ap.add_argument("--img", default=None, help="where to write the PNGs (default: DIR)")
    ap.add_argument("--law", default="adaptive-gradient", help="estimating law of the target table and figure 2")
    a = ap.parse_args()
    with open(os.path.join(a.dir, "campaign.json")) as f:
        doc = json.load(f)
    runs = doc["runs"]
    controllers = doc["controllers"]
    print("grid %s: %d runs, %s threads, %.1f s wall; detection: %s\n" % (
        doc["grid"], len(runs), doc["jobs"], doc["wall_time_s"], doc["detection"]))
    results_table(runs, controllers)
    targets(runs, a.law)
    img = a.img or a.dir
    os.makedirs(img, exist_ok=True)
    envelope(runs, controllers, os.path.join(img, "campaign_envelope.png"))
    estimates(runs, a.dir, a.law, os.path.join(img, "campaign_estimates.png"))


if __name__ == "__main__":
    main()
