#!/usr/bin/python3
"""Draws one run across the wet patch: mu in use against the configured mu and the patch's,
each wheel's slip (the plant's slip speed, shaded while the wheel slips, and the detector's
verdict), and the speed (ground truth and cmd_vel) over time.

Usage: slip_plot.py CSV OUT.png
       slip_plot.py --run KIWI_SLIP_ROUTE OUT.png   (runs `KIWI_SLIP_ROUTE --only route --csv ...` first)

CSV: the samples `kiwi_slip_route --csv` writes (sim::samplesCsv: the lockstep route with the
friction estimate on, one row per 100 Hz control cycle), or the file slip_patch.test writes with
csv:=FILE (its sim/wheel_slip samples: t_s, speed_mps, mu_in_use, slip_detected, slipping_1..3,
slip_speed_1..3_mps). Matplotlib, Agg backend. Prints the file it wrote.
"""
import csv
import os
import subprocess
import sys
import tempfile

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

PATCH_MU = 0.12


def load(path):
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    if not rows:
        sys.exit("slip_plot.py: %s has no samples" % path)
    cols = {k: [float(r[k]) for r in rows] for k in rows[0]}
    if "t_s" not in cols or "mu_in_use" not in cols:
        sys.exit("slip_plot.py: %s: needs the columns t_s and mu_in_use (kiwi_slip_route --csv)" % path)
    return cols


def shade(ax, t, flags, colour, label):
    """Spans where flags is 1."""
    start = None
    first = True
    for i, f in enumerate(flags):
        if f and start is None:
            start = t[i]
        if (not f or i == len(flags) - 1) and start is not None:
            ax.axvspan(start, t[i], color=colour, alpha=0.25, lw=0, label=label if first else None)
            first = False
            start = None


def plot(c, out):
    t = [v - c["t_s"][0] for v in c["t_s"]] if c["t_s"][0] > 1e6 else c["t_s"]  # a rostest CSV: ROS stamps
    fig, axes = plt.subplots(3, 1, figsize=(9, 7.5), sharex=True, dpi=100)
    ax = axes[0]
    if "mu_configured" in c:
        ax.plot(t, c["mu_configured"], color="0.5", ls="--", lw=1, label="configured mu")
    ax.axhline(PATCH_MU, color="tab:blue", ls=":", lw=1, label="the patch's mu (%.2f)" % PATCH_MU)
    ax.plot(t, c["mu_in_use"], color="tab:red", lw=1.8, label="mu in use (min(configured, estimate))")
    if "floor_mu_1" in c:
        on_patch = [int(min(c["floor_mu_%d" % i][k] for i in (1, 2, 3)) < 0.999 * c["mu_configured"][k])
                    for k in range(len(t))]
        shade(ax, t, on_patch, "tab:blue", "a wheel on the patch")
    ax.set_ylabel("friction coefficient")
    ax.set_ylim(0.0, 0.3)
    ax.legend(loc="lower right", fontsize=8)
    ax.set_title("Across a mu %.2f patch with the friction estimate (kiwi_slip_route, lockstep)" % PATCH_MU
                 if "floor_mu_1" in c else "Across a mu %.2f patch (slip_patch.test)" % PATCH_MU)

    ax = axes[1]
    colours = ("tab:orange", "tab:green", "tab:purple")
    for i in (1, 2, 3):
        ax.plot(t, c["slip_speed_%d_mps" % i], color=colours[i - 1], lw=1.2, label="wheel %d slip speed" % i)
    any_slip = [int(c["slipping_1"][k] or c["slipping_2"][k] or c["slipping_3"][k]) for k in range(len(t))]
    shade(ax, t, any_slip, "tab:red", "a wheel slipping (plant)")
    detected = [int(v) for v in c["slip_detected"]]
    lo = min(min(c["slip_speed_%d_mps" % i]) for i in (1, 2, 3))
    hi = max(max(c["slip_speed_%d_mps" % i]) for i in (1, 2, 3))
    band = 0.08 * max(hi - lo, 0.05)  # a strip below the curves where the detector says slip
    base = lo - 1.5 * band
    ax.fill_between(t, base, [base + band * d for d in detected], step="post",
                    color="black", lw=0, label="slip detected (IMU vs encoders)")
    ax.set_ylabel("slip speed [m/s]")
    ax.legend(loc="lower right", fontsize=8)

    ax = axes[2]
    ax.plot(t, c["speed_mps"], color="tab:blue", lw=1.5, label="speed (ground truth)")
    if "command_speed_mps" in c:
        ax.plot(t, c["command_speed_mps"], color="0.4", ls="--", lw=1, label="cmd_vel speed")
    shade(ax, t, any_slip, "tab:red", None)
    ax.set_ylabel("speed [m/s]")
    ax.set_xlabel("time [s]")
    ax.legend(loc="upper right", fontsize=8)
    for a in axes:
        a.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(out)
    print(out)


def main(argv):
    if len(argv) == 3 and argv[0] == "--run":
        with tempfile.TemporaryDirectory() as work:
            path = os.path.join(work, "route.csv")
            subprocess.run([argv[1], "--only", "route", "--csv", path], check=True, stdout=subprocess.DEVNULL)
            plot(load(path), argv[2])
        return
    if len(argv) != 2 or argv[0].startswith("-"):
        sys.exit(__doc__)
    plot(load(argv[0]), argv[1])


if __name__ == "__main__":
    main(sys.argv[1:])
