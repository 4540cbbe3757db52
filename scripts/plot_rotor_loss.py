#!/usr/bin/env python3
"""Plot a rotor-loss run of examples/rotor_loss_study (--csv ROTOR) to a PNG:
thrust-axis direction (vertical component, error), body rates, height, rotor speeds.

usage: rotor_loss_study --csv 1 > run.csv; scripts/plot_rotor_loss.py run.csv docs/img/rotor_loss_x450_m1.png
"""
import csv
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def main():
    if len(sys.argv) != 3:
        print(__doc__)
        return 2
    rows = list(csv.DictReader(open(sys.argv[1])))
    if not rows:
        print("no rows in", sys.argv[1])
        return 1
    col = {k: [float(r[k]) for r in rows] for k in rows[0]}
    t = col["t_s"]
    fig, ax = plt.subplots(4, 1, figsize=(8, 10), sharex=True)
    ax[0].plot(t, [-d for d in col["axis_d"]], label="thrust axis, up component")
    ax[0].plot(t, [e / 90.0 for e in col["axis_error_deg"]], label="axis error / 90 deg")
    ax[0].plot(t, col["reduced"], "--", label="reduced law active")
    ax[0].legend(loc="lower left", fontsize=8)
    for k in ("p_rad_s", "q_rad_s", "r_rad_s"):
        ax[1].plot(t, col[k], label=k)
    ax[1].set_ylabel("body rate [rad/s]")
    ax[1].legend(loc="lower left", fontsize=8)
    ax[2].plot(t, col["height_m"])
    ax[2].set_ylabel("height [m]")
    for k in ("w1", "w2", "w3", "w4"):
        ax[3].plot(t, col[k], label=k)
    ax[3].set_ylabel("rotor speed [rad/s]")
    ax[3].set_xlabel("t [s]")
    ax[3].legend(loc="upper left", fontsize=8)
    fig.tight_layout()
    fig.savefig(sys.argv[2], dpi=90)
    return 0


if __name__ == "__main__":
    sys.exit(main())
