#!/usr/bin/python3
"""Plots a sequence written by vikd_simulate: top-down path coloured by terrain, foot events,
speed and height over time with the terrain stretches, and the gait (contact) diagram.

    /usr/bin/python3 scripts/plot_simulation.py data/sequences/slippery_30s \
        docs/img/simulator_slippery.png [--gait_window 10 14]

Needs only numpy and matplotlib (Debian: python3-numpy, python3-matplotlib).
"""
import argparse
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

TERRAIN_COLORS = {
    "rigid": "#9e9e9e",
    "slippery": "#1f77b4",
    "soft": "#8c564b",
    "ramp": "#2ca02c",
    "step": "#d62728",
    "slope": "#bcbd22",
    "blackout": "#000000",
}


def read_csv(path):
    """Header names and rows (strings) of a vikd CSV, or (None, []) when absent."""
    if not os.path.exists(path):
        return None, []
    with open(path) as f:
        header = f.readline().lstrip("#").strip().split(",")
        rows = [line.strip().split(",") for line in f if line.strip()]
    return header, rows


def numeric(path):
    header, rows = read_csv(path)
    if header is None:
        return None, None
    return header, np.array([[float(x) for x in r] for r in rows]) if rows else np.zeros((0, len(header)))


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    parser.add_argument("sequence", help="sequence directory")
    parser.add_argument("output", help="PNG to write")
    parser.add_argument("--gait_window", nargs=2, type=float, metavar=("T0", "T1"),
                        help="time window [s] of the gait diagram (default: 4 s around the first slip)")
    args = parser.parse_args()

    _, gt = numeric(os.path.join(args.sequence, "groundtruth.csv"))
    if gt is None or len(gt) == 0:
        sys.exit("plot_simulation: %s has no groundtruth.csv" % args.sequence)
    t = (gt[:, 0] - gt[0, 0]) * 1e-9
    t0_ns = gt[0, 0]
    xyz = gt[:, 1:4]
    vel = gt[:, 8:11] if gt.shape[1] >= 11 else np.gradient(xyz, t, axis=0)
    speed = np.linalg.norm(vel[:, :2], axis=1)

    _, terrain_rows = read_csv(os.path.join(args.sequence, "terrain.csv"))
    terrain = [((int(r[0]) - t0_ns) * 1e-9, (int(r[1]) - t0_ns) * 1e-9, r[2]) for r in terrain_rows]
    _, event_rows = read_csv(os.path.join(args.sequence, "events.csv"))
    events = [((int(r[0]) - t0_ns) * 1e-9, (int(r[1]) - t0_ns) * 1e-9, r[2], r[3], float(r[4]))
              for r in event_rows]
    contact_header, contacts = numeric(os.path.join(args.sequence, "contacts.csv"))
    feet = contact_header[1:] if contact_header else []
    name = os.path.basename(os.path.normpath(args.sequence))

    fig = plt.figure(figsize=(13, 9))
    gs = fig.add_gridspec(3, 2, height_ratios=[1.0, 1.0, 0.9], width_ratios=[1.05, 1.0])
    ax_top = fig.add_subplot(gs[0:2, 0])
    ax_speed = fig.add_subplot(gs[0, 1])
    ax_z = fig.add_subplot(gs[1, 1], sharex=ax_speed)
    ax_gait = fig.add_subplot(gs[2, :])

    # (a) Top-down path, coloured by the terrain label of each stretch.
    ground = [iv for iv in terrain if iv[2] != "blackout"]
    for a, b, label in ground:
        m = (t >= a) & (t <= b)
        ax_top.plot(xyz[m, 0], xyz[m, 1], color=TERRAIN_COLORS.get(label, "m"), lw=2.2)
    ax_top.plot(xyz[0, 0], xyz[0, 1], "k^", ms=9, label="start")
    ax_top.plot(xyz[-1, 0], xyz[-1, 1], "ks", ms=7, label="end")
    for kind, marker, color in (("slip", "x", "#ff7f0e"), ("sink", "v", "#e377c2")):
        ts = [e[0] for e in events if e[3] == kind]
        if ts:
            idx = np.searchsorted(t, ts).clip(0, len(t) - 1)
            ax_top.plot(xyz[idx, 0], xyz[idx, 1], marker, color=color, ms=6, mew=1.5,
                        label="%s event (%d)" % (kind, len(ts)))
    for label in sorted({iv[2] for iv in ground}):
        ax_top.plot([], [], color=TERRAIN_COLORS.get(label, "m"), lw=3, label="terrain: " + label)
    ax_top.set_aspect("equal", adjustable="datalim")
    ax_top.set_xlabel("x [m]")
    ax_top.set_ylabel("y [m]")
    ax_top.set_title("%s: base path (top-down), %.0f s, %.1f m" %
                     (name, t[-1], np.sum(np.linalg.norm(np.diff(xyz[::40, :2], axis=0), axis=1))))
    ax_top.grid(alpha=0.3)
    ax_top.legend(loc="best", fontsize=8)

    # (b) Speed and (c) height with the terrain stretches shaded.
    for ax in (ax_speed, ax_z):
        for a, b, label in terrain:
            if label == "rigid":
                continue
            ax.axvspan(a, b, color=TERRAIN_COLORS.get(label, "m"),
                       alpha=0.15 if label != "blackout" else 0.25, lw=0)
        ax.grid(alpha=0.3)
    ax_speed.plot(t, speed, color="k", lw=1)
    for e in events:
        ax_speed.axvline(e[0], color="#ff7f0e" if e[3] == "slip" else "#e377c2", lw=0.6, alpha=0.7)
    ax_speed.set_ylabel("horizontal speed [m/s]")
    ax_speed.set_title("speed and height; shaded: non-rigid terrain, lines: foot events")
    ax_z.plot(t, xyz[:, 2], color="k", lw=1)
    ax_z.set_ylabel("base height z [m]")
    ax_z.set_xlabel("t [s]")

    # (d) Gait diagram: contact probability > 0.5 as bars, events on top.
    if contacts is not None and len(contacts):
        tc = (contacts[:, 0] - t0_ns) * 1e-9
        if args.gait_window:
            w0, w1 = args.gait_window
        else:
            slips = [e[0] for e in events]
            centre = slips[0] if slips else 0.5 * t[-1]
            w0, w1 = max(0.0, centre - 2.0), min(t[-1], centre + 2.0)
        m = (tc >= w0) & (tc <= w1)
        for i, foot in enumerate(feet):
            p = contacts[m, i + 1]
            ax_gait.fill_between(tc[m], i + 0.1, i + 0.1 + 0.8 * p, step="mid", color="#4c72b0",
                                 alpha=0.8, lw=0)
            for e in events:
                if e[2] == foot and e[1] >= w0 and e[0] <= w1:
                    ax_gait.axvspan(e[0], e[1], ymin=(i + 0.05) / len(feet), ymax=(i + 0.95) / len(feet),
                                    color="#ff7f0e" if e[3] == "slip" else "#e377c2", alpha=0.6)
                    ax_gait.text(e[0], i + 0.93, "%s %.2f" % (e[3], e[4]), fontsize=7, va="top")
        ax_gait.set_yticks(np.arange(len(feet)) + 0.5)
        ax_gait.set_yticklabels(feet)
        ax_gait.set_ylim(0, len(feet))
        ax_gait.set_xlim(w0, w1)
        ax_gait.set_xlabel("t [s]")
        ax_gait.set_title("gait: contact probability per foot (blue), slip [m/s] / sink [m] events")
        ax_gait.grid(alpha=0.3, axis="x")
    fig.tight_layout()
    fig.savefig(args.output, dpi=110)
    print("wrote %s" % args.output)


if __name__ == "__main__":
    main()
