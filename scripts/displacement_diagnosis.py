#!/usr/bin/env python3
"""Per-window diagnosis of the learned displacement on the estimator's own inputs.

    displacement_diagnosis.py MULTISEED_OUT [--preset FG-IKD] [--json FILE]

Reads every MULTISEED_OUT/runs/<name>/<sequence>/<preset>/displacements.csv written by
vikd_run (one row per network measurement, with the true displacement in the true heading frame
of the window start) and MULTISEED_OUT/seq/<name>/contacts.csv for the gait phase. Reports, in
the heading frame (x forward, y left, z up):
  - bias (mean error d̂ − d) and RMSE per axis, overall, per terrain and per sequence;
  - error correlation time per axis (first lag where the autocorrelation falls below 1/e, and
    the integrated time τ_int = (2·Σ ACF − 1)·Δt over lags up to the first zero crossing), and
    the low-frequency error σ_eff = std · √τ_int [m/√s]: the error that averaging the
    overlapping windows cannot remove (docs/learning.md §18; the smoother needs ≲ 0.01 m/√s);
  - σ calibration: fraction of errors within 1σ per axis, and NEES (mean Σ (e/σ)², ideal 3);
  - the same split by gait phase at the window start (stance pair), speed and turning rate.
Uses only the network output (net_*), not what the factor used, so oracle runs are excluded.
--write_model_yaml stores the median integrated correlation time per axis in a model.yaml as
error_correlation_s, from which the estimator sets the factors' inflation (docs/learning.md §13);
with --write_offset also the mean error per axis over all windows, added to the model's current
displacement_offset_m (the runs' net_* already had it subtracted), which inference subtracts.
"""
import argparse
import glob
import json
import math
import os
import sys

import numpy as np


def read_csv(path):
    with open(path) as f:
        header = f.readline().lstrip("#").strip().split(",")
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    return {h: data[:, k] for k, h in enumerate(header)}


def stance_pattern(contacts, t_ns):
    """Which feet are down at t (probability > 0.5): the trot's diagonal pairs, all, other."""
    k = np.searchsorted(contacts["t_ns"], t_ns)
    k = np.clip(k, 0, len(contacts["t_ns"]) - 1)
    down = {f: contacts[f][k] > 0.5 for f in ("LF_FOOT", "RF_FOOT", "LH_FOOT", "RH_FOOT")}
    out = np.full(len(t_ns), "other", dtype=object)
    lf_rh = down["LF_FOOT"] & down["RH_FOOT"] & ~down["RF_FOOT"] & ~down["LH_FOOT"]
    rf_lh = down["RF_FOOT"] & down["LH_FOOT"] & ~down["LF_FOOT"] & ~down["RH_FOOT"]
    four = down["LF_FOOT"] & down["RF_FOOT"] & down["LH_FOOT"] & down["RH_FOOT"]
    out[lf_rh], out[rf_lh], out[four] = "LF+RH", "RF+LH", "all four"
    return out


def correlation_times(e, dt):
    """(1/e time [s], integrated time [s], σ_eff [m/√s]) of one error series per axis."""
    res = []
    for a in range(3):
        x = e[:, a] - e[:, a].mean()
        n = len(x)
        if n < 10 or not np.any(x):
            res.append((float("nan"), float("nan"), float("nan")))
            continue
        f = np.fft.rfft(x, 2 * n)
        acf = np.fft.irfft(f * np.conj(f))[:n]
        acf /= acf[0]
        below = np.nonzero(acf < 1 / math.e)[0]
        t_e = below[0] * dt if len(below) else n * dt
        zero = np.nonzero(acf <= 0)[0]
        m = zero[0] if len(zero) else n
        t_int = (2 * acf[:m].sum() - 1) * dt
        res.append((t_e, t_int, x.std() * math.sqrt(t_int)))
    return res


def stats(e, sigma, true):
    if len(e) == 0:
        return None
    z = e / sigma
    return {"windows": int(len(e)), "bias": e.mean(axis=0), "rmse": np.sqrt((e ** 2).mean(axis=0)),
            "zero_motion_rmse": np.sqrt((true ** 2).mean(axis=0)),
            "within_1sigma": (np.abs(z) < 1).mean(axis=0), "nees": float((z ** 2).sum(1).mean())}


def fmt_row(label, s):
    b, r, w, zm = s["bias"], s["rmse"], s["within_1sigma"], s["zero_motion_rmse"]
    return (f"| {label} | {s['windows']} | {b[0]:+.3f} / {b[1]:+.3f} / {b[2]:+.4f} | "
            f"{r[0]:.3f} / {r[1]:.3f} / {r[2]:.4f} | {zm[0]:.3f} / {zm[1]:.3f} / {zm[2]:.4f} | "
            f"{w[0]:.2f} / {w[1]:.2f} / {w[2]:.2f} | "
            f"{s['nees']:.1f} |")


def table(title, groups):
    print(f"\n### {title}\n")
    print("| group | windows | bias x / y / z [m] | RMSE x / y / z [m] | zero-motion RMSE [m] "
          "| within 1σ x / y / z | NEES (3 ideal) |")
    print("|---|---|---|---|---|---|---|")
    for label, (e, s, t) in groups:
        st = stats(e, s, t)
        if st:
            print(fmt_row(label, st))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("out")
    ap.add_argument("--preset", default="FG-IKD")
    ap.add_argument("--json")
    ap.add_argument("--write_model_yaml", help="store the median integrated correlation time "
                    "as error_correlation_s in this model.yaml (validation runs only)")
    ap.add_argument("--write_offset", action="store_true", help="with --write_model_yaml: "
                    "also store the mean error per axis as displacement_offset_m")
    a = ap.parse_args()
    if a.write_offset and not a.write_model_yaml:
        ap.error("--write_offset needs --write_model_yaml")
    files = sorted(glob.glob(os.path.join(a.out, "runs", "*", "*", a.preset, "displacements.csv")))
    files = [f for f in files if "@" not in f.split(os.sep)[-4]]
    if not files:
        print(f"no displacements.csv under {a.out}/runs/*/*/{a.preset}", file=sys.stderr)
        return 1
    rows = []
    corr = []
    for f in files:
        name = f.split(os.sep)[-4]
        terrain = name.split("_")[0]
        d = read_csv(f)
        ok = d["has_truth"] > 0
        e = np.stack([d["net_" + c] - d["true_" + c] for c in "xyz"], 1)[ok]
        sigma = np.stack([d["sigma_" + c] for c in "xyz"], 1)[ok]
        true = np.stack([d["true_" + c] for c in "xyz"], 1)[ok]
        t0 = d["t_start_ns"][ok]
        seq_contacts = os.path.join(a.out, "seq", name, "contacts.csv")
        phase = (stance_pattern(read_csv(seq_contacts), t0) if os.path.exists(seq_contacts)
                 else np.full(len(t0), "unknown", dtype=object))
        dt = np.median(np.diff(d["t_end_ns"])) * 1e-9 if len(d["t_end_ns"]) > 1 else 0.05
        corr.append((name, terrain, correlation_times(e, dt)))
        for k in range(len(e)):
            rows.append((name, terrain, e[k], sigma[k], np.linalg.norm(true[k, :2]),
                         abs(d["yaw_rate_true"][ok][k]), phase[k], true[k]))
    E = np.array([r[2] for r in rows])
    S = np.array([r[3] for r in rows])
    speed = np.array([r[4] for r in rows])
    turn = np.array([r[5] for r in rows])
    terr = np.array([r[1] for r in rows])
    names = np.array([r[0] for r in rows])
    phase = np.array([r[6] for r in rows])
    T = np.array([r[7] for r in rows])
    print(f"{len(files)} sequences, {len(rows)} windows ({a.preset}, network output against "
          "the truth in the true heading frame)")
    sel = lambda m: (E[m], S[m], T[m])  # noqa: E731
    table("Overall and per terrain",
          [("all", (E, S, T))] + [(t, sel(terr == t)) for t in dict.fromkeys(terr)])
    table("Per sequence", [(n, sel(names == n)) for n in dict.fromkeys(names)])
    table("By gait phase at the window start (feet down)",
          [(p, sel(phase == p)) for p in sorted(set(phase))])
    bins = [(0, 0.2), (0.2, 0.5), (0.5, 0.8), (0.8, 9)]
    table("By horizontal speed (|d_xy| over the 1 s window) [m/s]",
          [(f"{lo}–{hi if hi < 9 else '∞'}", sel((speed >= lo) & (speed < hi)))
           for lo, hi in bins])
    bins = [(0, 0.1), (0.1, 0.3), (0.3, 0.6), (0.6, 9)]
    table("By turning rate |ψ̇| [rad/s]",
          [(f"{lo}–{hi if hi < 9 else '∞'}", sel((turn >= lo) & (turn < hi))) for lo, hi in bins])
    print("\n### Error correlation time per sequence [s] (1/e time; integrated 2·ΣACF·Δt)\n")
    print("| sequence | x | y | z |")
    print("|---|---|---|---|")
    for name, _, c in corr:
        print(f"| {name} | " + " | ".join(f"{te:.2f}; {ti:.2f}" for te, ti, _ in c) + " |")
    # [sequence, axis, (1/e time, integrated time, σ_eff)]
    per_seq = np.array([c for _, _, c in corr], dtype=float)
    med = np.nanmedian(per_seq[:, :, 0], axis=0)
    medi = np.nanmedian(per_seq[:, :, 1], axis=0)
    print(f"| median | {med[0]:.2f}; {medi[0]:.2f} | {med[1]:.2f}; {medi[1]:.2f} | "
          f"{med[2]:.2f}; {medi[2]:.2f} |")
    eff = per_seq[:, :, 2]
    print("\n### Low-frequency error σ_eff = std · √τ_int per sequence [cm/√s] "
          "(docs/learning.md §18)\n")
    print("| sequence | x | y | z |")
    print("|---|---|---|---|")
    for (name, _, _), row in zip(corr, eff):
        print(f"| {name} | " + " | ".join(f"{100 * v:.2f}" for v in row) + " |")
    med_eff = np.nanmedian(eff, axis=0)
    print("| median | " + " | ".join(f"{100 * v:.2f}" for v in med_eff) + " |")
    if a.write_model_yaml:
        import yaml
        doc = yaml.safe_load(open(a.write_model_yaml))
        doc["error_correlation_s"] = [round(float(v), 3) for v in medi]
        doc["error_correlation_source"] = (
            f"scripts/displacement_diagnosis.py on {len(files)} validation sequences "
            f"({os.path.abspath(a.out)}), median over sequences of the integrated time")
        if a.write_offset:
            old = np.asarray(doc.get("displacement_offset_m", [0.0, 0.0, 0.0]), dtype=float)
            doc["displacement_offset_m"] = [round(float(v), 5) for v in old + E.mean(axis=0)]
            doc["displacement_offset_source"] = (
                f"scripts/displacement_diagnosis.py --write_offset on {len(files)} validation "
                f"sequences ({os.path.abspath(a.out)}), mean error over {len(rows)} windows")
            print(f"\nwrote displacement_offset_m {doc['displacement_offset_m']}")
        with open(a.write_model_yaml, "w") as f:
            f.write("# Learned displacement model for vikd (docs/learning.md). Written by "
                    "apps/train/export.py.\n")
            yaml.safe_dump(doc, f, sort_keys=False, default_flow_style=None, width=100)
        print(f"\nwrote error_correlation_s {doc['error_correlation_s']} to {a.write_model_yaml}")
    if a.json:
        out = {"windows": len(rows), "overall": {k: (v.tolist() if hasattr(v, "tolist") else v)
                                                for k, v in stats(E, S, T).items()},
               "correlation_time_median_s": med.tolist(),
               "integrated_correlation_time_median_s": medi.tolist(),
               "sigma_eff_median_m_per_sqrt_s": med_eff.tolist()}
        json.dump(out, open(a.json, "w"), indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
