#!/usr/bin/python3
"""Plots of estimated trajectories against ground truth (docs/evaluation.md, "Plots").

    /usr/bin/python3 apps/plot_results.py --out DIR --reference gt.tum \
        --estimate FG-IKD=traj.tum [--estimate NAME=FILE ...] [--terrain terrain.csv] \
        [--rpe FG-IKD=rpe.csv ...] [--title TEXT]

Writes into DIR:
  xyz_vs_time.png      x, y, z [m] over time, every estimate against the ground truth, with the
                       non-rigid terrain intervals shaded (like Fig. 4 of Buchanan et al. 2021);
  trajectory_xy.png    the top-down (x, y) view;
  rpe_vs_distance.png  per-pair RPE over the distance travelled (only with --rpe; an RPE file
                       without pairs is skipped with a warning).

Inputs: trajectories in TUM (`t tx ty tz qx qy qz qw`, t in s) or EuRoC CSV (`.csv`:
`#t_ns,px,py,pz,qw,qx,qy,qz[,...]`), already aligned to the reference (vikd_evaluate
--aligned_out writes one); terrain CSV `#t_start_ns,t_end_ns,terrain`; RPE CSV
`#distance_m,t_s,error_m` (vikd_evaluate --rpe_out). Needs only numpy and matplotlib (Debian
python3-numpy, python3-matplotlib); uses the Agg backend, so no display is needed.
Exit status: 0 on success, 1 on bad input (the message names the file and line), 2 on bad
arguments.
"""

import argparse
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402  (after the backend is chosen)
import numpy as np  # noqa: E402
from matplotlib.patches import Patch  # noqa: E402

# Terrain types that are not shaded (normal, rigid ground).
RIGID_TERRAIN = {"", "rigid", "flat", "normal", "none"}
# Fixed colours for the simulator's terrain types; others take colours from EXTRA_COLOURS.
TERRAIN_COLOURS = {
    "slippery": "#5DA5DA",
    "soft": "#D9A441",
    "ramp": "#8CC152",
    "step": "#E9573F",
    "obstacle": "#E9573F",
    "blackout": "#9E9E9E",
    "mine": "#967ADC",
}
EXTRA_COLOURS = ["#F06EAA", "#4ECDC4", "#B5651D", "#6A5ACD", "#FFB347"]
# Estimate colours (colour-blind friendly, no black: black is the ground truth).
ESTIMATE_COLOURS = ["#0072B2", "#D55E00", "#009E73", "#CC79A7", "#E69F00", "#56B4E9",
                    "#8B4513", "#7F3C8D"]


class InputError(Exception):
    """Bad input file; the message names the file (and line)."""


def _data_rows(path):
    """Yields (line_number, stripped line) of non-blank, non-comment lines."""
    try:
        with open(path, "r", encoding="utf-8") as f:
            for number, line in enumerate(f, start=1):
                line = line.strip()
                if line and not line.startswith("#"):
                    yield number, line
    except OSError as e:
        raise InputError(f"{path}: cannot open: {e.strerror}") from None


def _numbers(path, number, fields, count, what):
    if len(fields) < count:
        raise InputError(f"{path}:{number}: expected {what} ({count} fields), got {len(fields)}")
    try:
        values = [float(v) for v in fields[:count]]
    except ValueError:
        raise InputError(f"{path}:{number}: expected numbers, got '{' '.join(fields)}'") from None
    if not np.all(np.isfinite(values)):
        raise InputError(f"{path}:{number}: expected finite numbers, got '{' '.join(fields)}'")
    return values


def read_trajectory(path):
    """Returns (t [s], xyz [m], Nx3) of a TUM or EuRoC CSV trajectory."""
    euroc = path.lower().endswith(".csv")
    times, xyz = [], []
    for number, line in _data_rows(path):
        if euroc:
            fields = [f.strip() for f in line.split(",")]
            values = _numbers(path, number, fields, 8, "t_ns,px,py,pz,qw,qx,qy,qz")
            t = int(fields[0]) * 1e-9 if fields[0].lstrip("-").isdigit() else values[0] * 1e-9
        else:
            fields = line.split()
            if len(fields) != 8:
                raise InputError(f"{path}:{number}: expected 8 fields 't tx ty tz qx qy qz qw', "
                                 f"got {len(fields)}")
            values = _numbers(path, number, fields, 8, "t tx ty tz qx qy qz qw")
            t = values[0]
        if times and t <= times[-1]:
            raise InputError(f"{path}:{number}: timestamps must be strictly increasing")
        times.append(t)
        xyz.append(values[1:4])
    if not times:
        raise InputError(f"{path}: no poses")
    return np.asarray(times), np.asarray(xyz)


def read_terrain(path):
    """Returns [(t_start [s], t_end [s], terrain)] from `#t_start_ns,t_end_ns,terrain`."""
    intervals = []
    for number, line in _data_rows(path):
        fields = [f.strip() for f in line.split(",")]
        if len(fields) != 3:
            raise InputError(f"{path}:{number}: expected t_start_ns,t_end_ns,terrain, "
                             f"got {len(fields)} fields")
        try:
            start, end = int(fields[0]), int(fields[1])
        except ValueError:
            raise InputError(f"{path}:{number}: expected integer nanoseconds") from None
        if end < start:
            raise InputError(f"{path}:{number}: t_end_ns is before t_start_ns")
        intervals.append((start * 1e-9, end * 1e-9, fields[2]))
    return intervals


def read_rpe(path):
    """Returns (distance [m], t [s], error [m]) from `#distance_m,t_s,error_m`."""
    rows = []
    for number, line in _data_rows(path):
        fields = [f.strip() for f in line.split(",")]
        if len(fields) != 3:
            raise InputError(f"{path}:{number}: expected distance_m,t_s,error_m, "
                             f"got {len(fields)} fields")
        rows.append(_numbers(path, number, fields, 3, "distance_m,t_s,error_m"))
    if not rows:  # a path shorter than the RPE delta: nothing to plot
        return np.empty(0), np.empty(0), np.empty(0)
    a = np.asarray(rows)
    return a[:, 0], a[:, 1], a[:, 2]


def named_path(text):
    """argparse type for NAME=PATH."""
    name, sep, path = text.partition("=")
    if not sep or not name or not path:
        raise argparse.ArgumentTypeError(f"expected NAME=PATH, got '{text}'")
    return name, path


def terrain_colours(intervals):
    """Colour per non-rigid terrain type, in order of first appearance."""
    colours = {}
    extra = 0
    for _, _, terrain in intervals:
        key = terrain.lower()
        if key in RIGID_TERRAIN or key in colours:
            continue
        if key in TERRAIN_COLOURS:
            colours[key] = TERRAIN_COLOURS[key]
        else:
            colours[key] = EXTRA_COLOURS[extra % len(EXTRA_COLOURS)]
            extra += 1
    return colours


def shade(ax, intervals, colours, to_axis=lambda t: t):
    for start, end, terrain in intervals:
        colour = colours.get(terrain.lower())
        if colour is not None:
            ax.axvspan(to_axis(start), to_axis(end), color=colour, alpha=0.25, linewidth=0,
                       zorder=0)


def terrain_handles(colours):
    return [Patch(facecolor=c, alpha=0.35, label=f"{name} terrain") for name, c in colours.items()]


def style(ax):
    ax.grid(True, which="major", alpha=0.35, linewidth=0.6)
    ax.grid(True, which="minor", alpha=0.12, linewidth=0.4)
    ax.minorticks_on()
    ax.tick_params(labelsize=9)
    for side in ("top", "right"):
        ax.spines[side].set_visible(False)


def plot_xyz(out, t0, reference, estimates, colours, intervals, tcolours, title):
    fig, axes = plt.subplots(3, 1, figsize=(11, 7.5), sharex=True)
    t_ref, p_ref = reference
    for axis, ax in enumerate(axes):
        shade(ax, intervals, tcolours, lambda t: t - t0)
        ax.plot(t_ref - t0, p_ref[:, axis], color="black", linewidth=1.6, label="ground truth",
                zorder=3)
        for name, (t, p) in estimates.items():
            ax.plot(t - t0, p[:, axis], color=colours[name], linewidth=1.2, label=name, zorder=4)
        ax.set_ylabel(f"{'xyz'[axis]} [m]", fontsize=10)
        style(ax)
    axes[-1].set_xlabel("time since start [s]", fontsize=10)
    handles = axes[0].get_legend_handles_labels()[0] + terrain_handles(tcolours)
    fig.suptitle(title or "Position over time", fontsize=12, y=0.985)
    fig.legend(handles=handles, loc="upper center", ncol=min(len(handles), 6), frameon=False,
               fontsize=9, bbox_to_anchor=(0.5, 0.955))
    fig.tight_layout(rect=(0, 0, 1, 0.94))
    fig.savefig(os.path.join(out, "xyz_vs_time.png"), dpi=150)
    plt.close(fig)


def plot_xy(out, reference, estimates, colours, title):
    fig, ax = plt.subplots(figsize=(7.5, 7.5))
    _, p_ref = reference
    ax.plot(p_ref[:, 0], p_ref[:, 1], color="black", linewidth=1.6, label="ground truth")
    for name, (_, p) in estimates.items():
        ax.plot(p[:, 0], p[:, 1], color=colours[name], linewidth=1.2, label=name)
    ax.plot(p_ref[0, 0], p_ref[0, 1], marker="o", color="black", markersize=7, linestyle="none",
            label="start")
    ax.plot(p_ref[-1, 0], p_ref[-1, 1], marker="s", color="black", markersize=6,
            markerfacecolor="white", linestyle="none", label="end")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x [m]", fontsize=10)
    ax.set_ylabel("y [m]", fontsize=10)
    ax.set_title(title or "Trajectory (top view)", fontsize=12)
    style(ax)
    ax.legend(fontsize=9, loc="best", framealpha=0.9)
    fig.tight_layout()
    fig.savefig(os.path.join(out, "trajectory_xy.png"), dpi=150)
    plt.close(fig)


def plot_rpe(out, rpes, colours, reference, intervals, tcolours, title):
    fig, ax = plt.subplots(figsize=(10, 4.8))
    t_ref, p_ref = reference
    distance = np.concatenate(([0.0], np.cumsum(np.linalg.norm(np.diff(p_ref, axis=0), axis=1))))
    # Terrain intervals mapped from time to distance along the reference.
    shade(ax, intervals, tcolours, lambda t: float(np.interp(t, t_ref, distance)))
    for name, (d, _, e) in rpes.items():
        rmse = float(np.sqrt(np.mean(e ** 2)))
        ax.plot(d, e, color=colours[name], marker="o", markersize=4, linewidth=1.2,
                label=f"{name} (RMSE {rmse:.3f} m)")
    ax.set_xlabel("distance travelled [m]", fontsize=10)
    ax.set_ylabel("RPE [m]", fontsize=10)
    ax.set_ylim(bottom=0.0)
    ax.set_xlim(left=0.0)
    ax.set_title(title or "Relative position error per segment", fontsize=12)
    style(ax)
    handles = ax.get_legend_handles_labels()[0] + terrain_handles(tcolours)
    ax.legend(handles=handles, fontsize=9, loc="upper left", framealpha=0.9)
    fig.tight_layout()
    fig.savefig(os.path.join(out, "rpe_vs_distance.png"), dpi=150)
    plt.close(fig)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", required=True, help="output folder (created)")
    parser.add_argument("--reference", required=True, help="ground truth (TUM or EuRoC .csv)")
    parser.add_argument("--estimate", action="append", type=named_path, default=[],
                        metavar="NAME=FILE", help="aligned estimate (repeatable)")
    parser.add_argument("--terrain", help="terrain intervals CSV (#t_start_ns,t_end_ns,terrain)")
    parser.add_argument("--rpe", action="append", type=named_path, default=[],
                        metavar="NAME=FILE", help="per-pair RPE CSV (repeatable)")
    parser.add_argument("--title", default="", help="prefix of the plot titles")
    args = parser.parse_args(argv)
    if not args.estimate and not args.rpe:
        parser.error("give at least one --estimate or --rpe")
    try:
        reference = read_trajectory(args.reference)
        estimates = {name: read_trajectory(path) for name, path in args.estimate}
        rpes = {name: read_rpe(path) for name, path in args.rpe}
        intervals = read_terrain(args.terrain) if args.terrain else []
    except InputError as e:
        print(f"plot_results.py: error: {e}", file=sys.stderr)
        return 1
    for name in [n for n, (d, _, _) in rpes.items() if d.size == 0]:
        print(f"plot_results.py: warning: {dict(args.rpe)[name]}: no RPE pairs, not plotted",
              file=sys.stderr)
        del rpes[name]
    names = list(dict.fromkeys([n for n, _ in args.estimate] + [n for n, _ in args.rpe]))
    colours = {n: ESTIMATE_COLOURS[i % len(ESTIMATE_COLOURS)] for i, n in enumerate(names)}
    tcolours = terrain_colours(intervals)
    os.makedirs(args.out, exist_ok=True)
    t0 = reference[0][0]
    prefix = f"{args.title}: " if args.title else ""
    if estimates:
        plot_xyz(args.out, t0, reference, estimates, colours, intervals, tcolours,
                 prefix + "position over time" if prefix else "")
        plot_xy(args.out, reference, estimates, colours,
                prefix + "trajectory (top view)" if prefix else "")
    if rpes:
        plot_rpe(args.out, rpes, colours, reference, intervals, tcolours,
                 prefix + "relative position error" if prefix else "")
    return 0


if __name__ == "__main__":
    sys.exit(main())
