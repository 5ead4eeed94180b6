#!/usr/bin/env python3
"""Tables of a scripts/paper_tables.sh run: the paper's Table 1 (filters) and Table 2 (factor
graphs) on our terrains, with the paper's numbers for reference.

    paper_tables.py OUT --expected flat_4101,slippery_4201,... [--json FILE]

Every expected sequence gets a row; a missing run is marked failed and counted, never left out
silently. Per terrain: geometric mean over the seeds of APE rmse and 5 m RPE rmse [m], and of the
per-sequence ratios EKF-IKD / EKF-IK and FG / EKF. NEES: mean over a run's output states of the
filter's position (dimension 3) and yaw (dimension 1) NEES (metrics.json consistency/), then
the mean over the runs.
"""
import argparse
import glob
import json
import math
import os
import sys

PRESETS = ["EKF-ID", "EKF-IK", "EKF-IKD", "FG-IK", "FG-IKD"]
# The paper's Tables 1 and 2 (ANYmal, one sequence per terrain): APE, 5 m RPE [m].
PAPER = {
    "flat": {"TLIO": (1.88, 0.58), "EKF-IK": (0.42, 0.19), "EKF-IKD": (0.20, 0.16),
             "FG-IK": (0.36, 0.25), "FG-IKD": (0.22, 0.24)},
    "slippery": {"TLIO": (0.28, 0.35), "EKF-IK": (0.38, 0.20), "EKF-IKD": (0.20, 0.12),
                 "FG-IK": (0.23, 0.18), "FG-IKD": (0.20, 0.17)},
    "soft": {"TLIO": (0.31, 0.31), "EKF-IK": (0.53, 0.24), "EKF-IKD": (0.24, 0.16),
             "FG-IK": (0.44, 0.28), "FG-IKD": (0.39, 0.23)},
    "obstacle": {"TLIO": (0.37, 0.44), "EKF-IK": (0.39, 0.22), "EKF-IKD": (0.27, 0.22),
                 "FG-IK": (0.23, 0.18), "FG-IKD": (0.21, 0.18)},
}


def gmean(xs):
    xs = [x for x in xs if x is not None and x > 0 and math.isfinite(x)]
    return math.exp(sum(math.log(x) for x in xs) / len(xs)) if xs else float("nan")


def mean(xs):
    xs = [x for x in xs if x is not None and math.isfinite(x)]
    return sum(xs) / len(xs) if xs else float("nan")


def load(run_dir):
    f = os.path.join(run_dir, "metrics.json")
    if not os.path.exists(f):
        return None
    j = json.load(open(f))
    if "ape" not in j or j["ape"].get("rmse") is None:
        return None
    c = j.get("consistency", {})
    return {"ape": j["ape"]["rmse"], "rpe": j["rpe"]["rmse"], "rtf": j.get("realtime_factor"),
            "nees_p": c.get("nees_position_mean"), "nees_yaw": c.get("nees_yaw_mean"),
            "updaters": j.get("updaters", {})}


def find_sequence(runs, expected):
    scenario, seed = expected.rsplit("_", 1)
    hits = glob.glob(os.path.join(runs, f"{scenario}_*_seed{seed}"))
    return hits[0] if hits else None


def fmt(x, p=3):
    return "n/a" if x is None or not math.isfinite(x) else f"{x:.{p}f}"


def table(header, rows):
    print("| " + " | ".join(header) + " |")
    print("|" + "---|" * len(header))
    for r in rows:
        print("| " + " | ".join(r) + " |")
    print()


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("out")
    ap.add_argument("--expected", required=True)
    ap.add_argument("--json")
    a = ap.parse_args()
    runs = os.path.join(a.out, "runs")
    results, failed = [], []
    for name in a.expected.split(","):
        scenario = name.rsplit("_", 1)[0]
        d = find_sequence(runs, name)
        m = {p: (load(os.path.join(d, p)) if d else None) for p in PRESETS}
        for p in PRESETS:
            if m[p] is None:
                failed.append(f"{name}/{p}")
        results.append({"scenario": scenario, "name": name, "runs": m})

    print("Per sequence: APE rmse / 5 m RPE rmse [m]\n")
    table(["sequence"] + PRESETS + ["EKF-IKD/EKF-IK RPE"],
          [[r["name"]] + [("failed" if r["runs"][p] is None else
                           f"{fmt(r['runs'][p]['ape'])} / {fmt(r['runs'][p]['rpe'])}")
                          for p in PRESETS] +
           [fmt(ratio(r, "EKF-IKD", "EKF-IK", "rpe"), 2)] for r in results])

    scenarios = list(dict.fromkeys(r["scenario"] for r in results))
    print("Per terrain, geometric mean over the seeds: APE / 5 m RPE [m]\n")
    rows = []
    for s in scenarios:
        rs = [r for r in results if r["scenario"] == s]
        row = [s, str(len(rs))]
        for p in PRESETS:
            row.append(f"{fmt(gmean([r['runs'][p]['ape'] for r in rs if r['runs'][p]]))} / "
                       f"{fmt(gmean([r['runs'][p]['rpe'] for r in rs if r['runs'][p]]))}")
        rows.append(row)
    table(["terrain", "seeds"] + PRESETS, rows)

    print("The paper (ANYmal, one sequence per terrain; TLIO is its IMU-only column, our "
          "EKF-ID): APE / 5 m RPE [m]\n")
    table(["terrain", "TLIO", "EKF-IK", "EKF-IKD", "FG-IK", "FG-IKD"],
          [[s] + [f"{PAPER[s][p][0]:.2f} / {PAPER[s][p][1]:.2f}"
                  for p in ["TLIO", "EKF-IK", "EKF-IKD", "FG-IK", "FG-IKD"]]
           for s in scenarios if s in PAPER])

    print("Ratios (geometric mean of per-sequence ratios)\n")
    rows = []
    for s in scenarios:
        rs = [r for r in results if r["scenario"] == s]
        g = lambda a_, b_, k: gmean([ratio(r, a_, b_, k) for r in rs])  # noqa: E731
        rows.append([s, fmt(g("EKF-IKD", "EKF-IK", "ape"), 2), fmt(g("EKF-IKD", "EKF-IK", "rpe"), 2),
                     fmt(g("FG-IK", "EKF-IK", "ape"), 2), fmt(g("FG-IKD", "EKF-IKD", "ape"), 2),
                     fmt(g("FG-IKD", "FG-IK", "ape"), 2), fmt(g("FG-IKD", "FG-IK", "rpe"), 2)])
    table(["terrain", "EKF-IKD/EKF-IK APE", "EKF-IKD/EKF-IK RPE", "FG-IK/EKF-IK APE",
           "FG-IKD/EKF-IKD APE", "FG-IKD/FG-IK APE", "FG-IKD/FG-IK RPE"], rows)

    print("Filter consistency: mean NEES over the runs (position, expected 3; yaw, expected 1)\n")
    rows = []
    for p in ["EKF-ID", "EKF-IK", "EKF-IKD"]:
        for s in scenarios:
            ms = [r["runs"][p] for r in results if r["scenario"] == s and r["runs"][p]]
            rows.append([p, s, str(len(ms)), fmt(mean([m["nees_p"] for m in ms]), 2),
                         fmt(mean([m["nees_yaw"] for m in ms]), 2),
                         fmt(gmean([m["rtf"] for m in ms]), 0)])
    table(["preset", "terrain", "runs", "NEES position", "NEES yaw", "real-time factor (gmean)"],
          rows)

    icub = sorted(glob.glob(os.path.join(a.out, "icub", "*")))
    icub = [d for d in icub if os.path.isdir(d)]
    if icub:
        print("Real iCub walking (data/config/icub_walking.yaml): APE / RPE [m]\n")
        table(["recording", "EKF-IK", "FG-IK"],
              [[os.path.basename(d)] + [
                  (lambda m: "failed" if m is None else f"{fmt(m['ape'])} / {fmt(m['rpe'])}")(
                      load(os.path.join(d, p))) for p in ["EKF-IK", "FG-IK"]] for d in icub])

    print(f"runs expected {len(results) * len(PRESETS)}, failed {len(failed)}"
          f"{': ' + ', '.join(failed) if failed else ''}")
    if a.json:
        json.dump({"results": results, "failed": failed}, open(a.json, "w"), indent=1)
    return 0


def ratio(r, a_, b_, key):
    x, y = r["runs"].get(a_), r["runs"].get(b_)
    if x is None or y is None or not y[key]:
        return None
    return x[key] / y[key]


if __name__ == "__main__":
    sys.exit(main())
