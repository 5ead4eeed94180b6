#!/usr/bin/env python3
"""Per-window errors of the learned displacement and of FG-IK around board slips.

    /usr/bin/python3 scripts/slide_windows.py DIR

DIR is a scripts/run_multiseed.sh output directory whose sequences were simulated with
--sim_args "--board_slip_rate_hz=R" (docs/simulator.md "Board slips"). For every 1 s window of
FG-IKD's displacements.csv (network output net_*, ground truth true_*, both in the heading frame
of the window's start) it computes the network's error and the error of FG-IK's own
displacement over the same window (its trajectory, rotated into the same frame), and splits the
windows into those that overlap a board slip of events.csv and the others
(docs/learning.md §13 "Board slips").
"""
import glob
import os
import sys

import numpy as np


def load_tum(path):
    a = np.loadtxt(path)
    return a[:, 0], a[:, 1:4]


def interp(t, times, positions):
    return np.stack([np.interp(t, times, positions[:, k]) for k in range(3)], 1)


def board_slips(seq_dir):
    slides = []
    with open(os.path.join(seq_dir, 'events.csv')) as f:
        for line in f:
            cells = line.strip().split(',')
            if len(cells) == 5 and cells[3] == 'board_slip':
                slides.append((int(cells[0]) * 1e-9, int(cells[1]) * 1e-9))
    return slides


def sequence_windows(run_dir, seq_dir):
    """(overlaps a slide, network error, FG-IK error) per window, x and y [m]."""
    names = [d for d in glob.glob(os.path.join(run_dir, '*')) if os.path.isdir(d)]
    if len(names) != 1:
        return None
    out = names[0]
    csv = os.path.join(out, 'FG-IKD', 'displacements.csv')
    tum = os.path.join(out, 'FG-IK', 'trajectory.tum')
    if not (os.path.exists(csv) and os.path.exists(tum)):
        return None
    d = np.genfromtxt(csv, delimiter=',', names=True)
    d = d[d['has_truth'] == 1]
    times, positions = load_tum(tum)
    t0, t1 = d['t_start_ns'] * 1e-9, d['t_end_ns'] * 1e-9
    dp = interp(t1, times, positions) - interp(t0, times, positions)
    c, s = np.cos(d['yaw_true']), np.sin(d['yaw_true'])
    fg_ik = np.stack([c * dp[:, 0] + s * dp[:, 1], -s * dp[:, 0] + c * dp[:, 1]], 1)
    truth = np.stack([d['true_x'], d['true_y']], 1)
    net = np.stack([d['net_x'], d['net_y']], 1)
    overlap = np.zeros(len(d), bool)
    for a, b in board_slips(seq_dir):
        overlap |= (t0 < b) & (t1 > a)
    return overlap, net - truth, fg_ik - truth


def main():
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    root = sys.argv[1]
    rows, missing = [], []
    for run_dir in sorted(glob.glob(os.path.join(root, 'runs', '*'))):
        name = os.path.basename(run_dir)
        if '@' in name or not os.path.isdir(run_dir):
            continue  # variants and logs
        r = sequence_windows(run_dir, os.path.join(root, 'seq', name))
        (missing if r is None else rows).append(name if r is None else r)
    if missing:
        print(f'no FG-IKD/FG-IK outputs for: {", ".join(missing)}')
    if not rows:
        sys.exit('no runs with outputs under ' + root)
    overlap = np.concatenate([r[0] for r in rows])
    e_net = np.concatenate([r[1] for r in rows])
    e_ik = np.concatenate([r[2] for r in rows])
    print(f'{len(rows)} sequences, {len(overlap)} windows')
    print('| windows | n | network RMSE x / y [m] | FG-IK RMSE x / y [m] | network mean x | FG-IK mean x |')
    print('|---|---|---|---|---|---|')
    for label, m in (('overlapping a board slip', overlap), ('the others', ~overlap)):
        if not m.any():
            continue
        rn = np.sqrt((e_net[m] ** 2).mean(0))
        ri = np.sqrt((e_ik[m] ** 2).mean(0))
        print(f'| {label} | {m.sum()} | {rn[0]:.3f} / {rn[1]:.3f} | {ri[0]:.3f} / {ri[1]:.3f} | '
              f'{e_net[m, 0].mean():+.3f} | {e_ik[m, 0].mean():+.3f} |')


if __name__ == '__main__':
    main()
