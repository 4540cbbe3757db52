#!/usr/bin/env python3
"""Run every scenario x controller x preset (x attitude/altitude mode) with quadftc-sim,
then draw figures like the paper's Figs. 10-12 and write a markdown comparison table.

Usage: reproduce.py CLI OUT_DIR [--jobs N] [--seed N] [--no-altitude]

CLI is the built quadftc-sim; OUT_DIR receives runs/, figures/ and results.md.
"""
import argparse
import csv
import json
import os
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

PRESETS = ["tuned", "paper"]
CONTROLLERS = []  # every controller quadftc-sim has (--list-controllers), filled in main()


def controllers(cli):
    out = subprocess.run([cli, "--list-controllers"], check=True, capture_output=True, text=True).stdout
    # "switching" flies the rotor-loss loop (its own metrics; docs/rotor_loss.md), not the
    # closed loop the table compares.
    return [line.split()[0] for line in out.splitlines() if line.strip() and line.split()[0] != "switching"]


def scenarios(cli):
    out = subprocess.run([cli, "--list"], check=True, capture_output=True, text=True).stdout
    return [line.split()[0] for line in out.splitlines() if line.strip()]


def run_one(job):
    cli, out, sc, ctrl, preset, mode, seed = job
    d = os.path.join(out, "runs", f"{sc}_{ctrl}_{preset}_{mode}")
    cmd = [cli, "--scenario", sc, "--controller", ctrl, "--preset", preset, "--out", d, "--seed", str(seed)]
    if mode == "altitude":
        cmd.append("--altitude")
    p = subprocess.run(cmd, capture_output=True, text=True)
    if p.returncode != 0:
        return job, None, p.stderr.strip()
    with open(os.path.join(d, "metrics.json")) as f:
        return job, json.load(f), ""


def load(d):
    with open(os.path.join(d, "timeseries.csv")) as f:
        rows = list(csv.DictReader(f))
    cols = {k: [float(r[k]) for r in rows] for k in rows[0]} if rows else {}
    return cols


def fault_line(ax, m):
    if m.get("fault_time_s") is not None:
        ax.axvline(m["fault_time_s"], color="r", ls="--", lw=1)


def paper_figure(out, run_dir, m, title, path):
    c = load(run_dir)
    if not c:
        return False
    t = c["t_s"]
    fig, ax = plt.subplots(4, 1, figsize=(8, 10), sharex=True)
    for k, lab, col in (("roll", "roll", "C0"), ("pitch", "pitch", "C1"), ("yaw", "yaw", "C2")):
        ax[0].plot(t, c[f"{k}_deg"], col, lw=1, label=f"{lab} (true)")
        ax[0].plot(t, c[f"{k}_est_deg"], col, lw=0.8, ls=":", label=f"{lab} (Madgwick)")
    ax[0].set_ylabel("(a) attitude [deg]")
    ax[0].legend(ncol=3, fontsize=7)
    for s in range(1, 5):
        ax[1].plot(t, c[f"rpm{s}"], lw=1, label=f"rotor {s}")
    ax[1].axhline(14000, color="k", ls="-.", lw=1, label="14,000 rpm limit")
    ax[1].set_ylabel("(b) rotor speed [rpm]")
    ax[1].legend(ncol=5, fontsize=7)
    for s in range(1, 5):
        ax[2].plot(t, c[f"theta_rho_hat{s}"], lw=1, label=f"rotor {s}")
        ax[2].plot(t, [1 - a for a in c[f"alpha{s}"]], lw=0.6, ls="--", color=f"C{s - 1}")
        ax[3].plot(t, c[f"theta_kappa_hat{s}"], lw=1, label=f"rotor {s}")
        ax[3].plot(t, [1 - b for b in c[f"beta{s}"]], lw=0.6, ls="--", color=f"C{s - 1}")
    ax[2].set_ylabel("(c) theta_rho_hat")
    ax[3].set_ylabel("(d) theta_kappa_hat")
    ax[2].legend(ncol=4, fontsize=7, title="solid: estimate, dashed: true 1 - alpha/beta", title_fontsize=7)
    ax[3].set_xlabel("t [s]")
    for a in ax:
        fault_line(a, m)
        a.grid(alpha=0.3)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)
    return True


def tilt_comparison(out, results, sc, preset, mode, path):
    fig, ax = plt.subplots(figsize=(8, 3.5))
    m0 = None
    for ctrl in CONTROLLERS:
        key = (sc, ctrl, preset, mode)
        if key not in results:
            continue
        c = load(os.path.join(out, "runs", f"{sc}_{ctrl}_{preset}_{mode}"))
        if c:
            ax.plot(c["t_s"], c["tilt_deg"], lw=1, label=ctrl)
            m0 = results[key]
    if m0 is None:
        plt.close(fig)
        return False
    fault_line(ax, m0)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("true tilt [deg]")
    ax.set_title(f"{sc}, {preset} preset, {mode} mode: tilt by controller", fontsize=10)
    ax.legend()
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)
    return True


def fmt(v, digits=2):
    if v is None:
        return "—"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, list):
        return "(" + ", ".join(f"{x:.3f}" for x in v) + ")"
    return f"{v:.{digits}f}"


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("cli")
    ap.add_argument("out")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--no-altitude", action="store_true", help="attitude mode only")
    a = ap.parse_args()
    cli = os.path.abspath(a.cli)
    out = os.path.abspath(a.out)
    os.makedirs(os.path.join(out, "figures"), exist_ok=True)
    CONTROLLERS[:] = controllers(cli)
    modes = ["attitude"] if a.no_altitude else ["attitude", "altitude"]
    jobs = [(cli, out, sc, ctrl, p, mode, a.seed) for sc in scenarios(cli) for ctrl in CONTROLLERS
            for p in PRESETS for mode in modes]
    results, failures = {}, []
    with ThreadPoolExecutor(max_workers=max(1, a.jobs)) as pool:
        for job, m, err in pool.map(run_one, jobs):
            key = job[2:6]
            if m is None:
                failures.append((key, err))
            else:
                results[key] = m
    figs = []
    for sc, n in (("exp1", "fig10_exp1_adaptive"), ("exp2", "fig12_exp2_adaptive")):
        for p in PRESETS:
            key = (sc, "adaptive", p, "attitude")
            if key in results:
                path = os.path.join(out, "figures", f"{n}_{p}.png")
                if paper_figure(out, os.path.join(out, "runs", f"{sc}_adaptive_{p}_attitude"), results[key],
                                f"{sc}: adaptive FTC, {p} preset (cf. paper Fig. {n[3:5]})", path):
                    figs.append(path)
    key = ("exp1", "pid", "tuned", "attitude")
    if key in results:
        path = os.path.join(out, "figures", "fig11_exp1_pid_tuned.png")
        if paper_figure(out, os.path.join(out, "runs", "exp1_pid_tuned_attitude"), results[key],
                        "exp1: PID, tuned preset (cf. paper Fig. 11)", path):
            figs.append(path)
    for sc in scenarios(cli):
        path = os.path.join(out, "figures", f"tilt_{sc}_tuned_attitude.png")
        if tilt_comparison(out, results, sc, "tuned", "attitude", path):
            figs.append(path)

    lines = ["# quadftc-sim results", "",
             f"seed {a.seed}; metrics as defined in docs/reproduction.md; '—' = null (never recovered / no window).",
             "", "| scenario | controller | preset | mode | diverged | peak tilt [deg] | rms tilt [deg] "
             "| rms est. tilt [deg] | recovery [s] | yaw drift [deg] | saturated | theta_rho_hat | theta_kappa_hat "
             "| max theta_hat | x real time |", "|" + "---|" * 15]
    for key in sorted(results):
        m = results[key]
        lines.append("| " + " | ".join([key[0], key[1], key[2], key[3], fmt(m["diverged"]),
                                         fmt(m["peak_tilt_deg_after_fault"]), fmt(m["rms_tilt_deg"], 3),
                                         fmt(m.get("rms_tilt_estimate_deg"), 3), fmt(m["recovery_time_s"]),
                                         fmt(m["max_abs_yaw_drift_deg"], 1), fmt(m["saturated_fraction"], 3),
                                         fmt(m["theta_rho_hat"]), fmt(m["theta_kappa_hat"]),
                                         fmt(m.get("max_theta_hat"), 3), fmt(m["sim_speed_x_realtime"], 0)]) + " |")
    if failures:
        lines += ["", "## Runs that did not complete", ""]
        lines += [f"- {' '.join(k)}: {e}" for k, e in failures]
    with open(os.path.join(out, "results.md"), "w") as f:
        f.write("\n".join(lines) + "\n")
    print(f"reproduce.py: {len(results)} runs ({len(failures)} not available) in {out}/runs")
    print(f"reproduce.py: table   {out}/results.md")
    for p in figs:
        print(f"reproduce.py: figure  {p}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
