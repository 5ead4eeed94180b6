#!/usr/bin/env python3
"""Per-sequence table and geometric means of a scripts/run_multiseed.sh run.

    multiseed_table.py OUT FIRST LAST SCENARIOS [--mine SEED] [--json FILE]

Every expected sequence (scenario k, seed + 100·k for seed in FIRST..LAST) gets a row; a run
without metrics is marked failed and counted, never silently left out of the means. Columns:
APE rmse, RPE rmse, |final yaw error| (last pose of trajectory_aligned.tum against the ground
truth at that time, degrees) for FG-IK and FG-IKD, then FG-IKD / FG-IK ratios, then one ratio
pair per variant (runs/<name>@<variant>).
"""
import argparse
import glob
import json
import math
import os
import sys


def read_tum(path):
    rows = []
    with open(path) as f:
        for line in f:
            if line.startswith("#") or not line.strip():
                continue
            rows.append([float(v) for v in line.split()])
    return rows


def yaw_of(qx, qy, qz, qw):
    return math.atan2(2 * (qw * qz + qx * qy), 1 - 2 * (qy * qy + qz * qz))


def final_yaw_error_deg(run_dir):
    est = glob.glob(os.path.join(run_dir, "trajectory_aligned.tum"))
    gt = os.path.join(os.path.dirname(run_dir.rstrip("/")), "groundtruth.tum")
    if not est or not os.path.exists(gt):
        return None
    e = read_tum(est[0])
    g = read_tum(gt)
    if not e or not g:
        return None
    t = e[-1][0]
    nearest = min(g, key=lambda r: abs(r[0] - t))
    d = yaw_of(*e[-1][4:8]) - yaw_of(*nearest[4:8])
    return abs(math.degrees(math.remainder(d, 2 * math.pi)))


def load(runs, name, preset):
    f = glob.glob(os.path.join(runs, name, "*", preset, "metrics.json"))
    if not f:
        return None
    j = json.load(open(f[0]))
    if "ape" not in j:
        return None
    return {"ape": j["ape"]["rmse"], "rpe": j["rpe"]["rmse"],
            "yaw": final_yaw_error_deg(os.path.dirname(f[0])),
            "rtf": j.get("realtime_factor"), "plugins": j.get("plugins", {})}


def print_header(base, per_variant, variants):
    """A markdown table header: the base columns, then `per_variant` columns for each variant."""
    cols = [c for c in base] + [c.format(v=v) for v in variants for c in per_variant]
    print("| " + " | ".join(cols) + " |")
    print("|" + "---|" * len(cols))


def gmean(xs):
    xs = [x for x in xs if x is not None and x > 0]
    return math.exp(sum(math.log(x) for x in xs) / len(xs)) if xs else float("nan")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("out")
    ap.add_argument("first", type=int)
    ap.add_argument("last", type=int)
    ap.add_argument("scenarios")
    ap.add_argument("--mine", type=int)
    ap.add_argument("--json")
    a = ap.parse_args()
    runs = os.path.join(a.out, "runs")
    names = []
    for k, s in enumerate(a.scenarios.split(",")):
        names += [(s, f"{s}_{seed + 100 * k}") for seed in range(a.first, a.last + 1)]
    if a.mine:
        names.append(("mine", f"mine_{a.mine}"))
    variants = sorted({os.path.basename(p).split("@", 1)[1]
                       for p in glob.glob(os.path.join(runs, "*@*")) if os.path.isdir(p)})
    print_header(["sequence", "FG-IK APE", "FG-IK RPE", "FG-IK yaw°", "FG-IKD APE", "FG-IKD RPE",
                  "FG-IKD yaw°", "APE ratio", "RPE ratio"],
                 ["{v} APE ratio", "{v} RPE ratio", "{v} yaw°"], variants)
    rows, failed = [], []
    fmt = lambda x, p=3: "n/a" if x is None else f"{x:.{p}f}"  # noqa: E731
    for scenario, name in names:
        ik, ikd = load(runs, name, "FG-IK"), load(runs, name, "FG-IKD")
        var = {v: load(runs, f"{name}@{v}", "FG-IKD") for v in variants}
        if ik is None or ikd is None:
            failed.append(name)
            print(f"| {name} | " + ("failed |" if ik is None else f"{fmt(ik['ape'])} | "
                                    f"{fmt(ik['rpe'])} | {fmt(ik['yaw'], 1)} |") +
                  (" failed |" if ikd is None else f" {fmt(ikd['ape'])} |"))
            continue
        line = (f"| {name} | {fmt(ik['ape'])} | {fmt(ik['rpe'])} | {fmt(ik['yaw'], 1)} | "
                f"{fmt(ikd['ape'])} | {fmt(ikd['rpe'])} | {fmt(ikd['yaw'], 1)} | "
                f"{ikd['ape'] / ik['ape']:.2f} | {ikd['rpe'] / ik['rpe']:.2f} |")
        for v in variants:
            m = var[v]
            line += (" failed | failed | failed |" if m is None else
                     f" {m['ape'] / ik['ape']:.2f} | {m['rpe'] / ik['rpe']:.2f} | "
                     f"{fmt(m['yaw'], 1)} |")
        print(line)
        rows.append({"scenario": scenario, "name": name, "FG-IK": ik, "FG-IKD": ikd,
                     "variants": var})
    print()
    print_header(["scenario", "sequences", "failed", "APE ratio (gmean)", "max APE ratio",
                  "RPE ratio (gmean)", "yaw° FG-IK (gmean)", "yaw° FG-IKD (gmean)"],
                 ["{v}: APE / max / RPE / yaw°"], variants)
    scenarios = list(dict.fromkeys(s for s, _ in names)) + ["all"]
    for s in scenarios:
        rs = [r for r in rows if s == "all" or r["scenario"] == s]
        nf = sum(1 for sc, n in names if n in failed and (s == "all" or sc == s))
        if not rs:
            print(f"| {s} | 0 | {nf} | | | | | |")
            continue
        ape = [r["FG-IKD"]["ape"] / r["FG-IK"]["ape"] for r in rs]
        rpe = [r["FG-IKD"]["rpe"] / r["FG-IK"]["rpe"] for r in rs]
        line = (f"| {s} | {len(rs)} | {nf} | {gmean(ape):.2f} | {max(ape):.2f} | "
                f"{gmean(rpe):.2f} | {gmean([r['FG-IK']['yaw'] for r in rs]):.2f} | "
                f"{gmean([r['FG-IKD']['yaw'] for r in rs]):.2f} |")
        for v in variants:
            ok = [r for r in rs if r["variants"][v] is not None]
            if not ok:
                line += " failed |"
                continue
            va = [r["variants"][v]["ape"] / r["FG-IK"]["ape"] for r in ok]
            vr = [r["variants"][v]["rpe"] / r["FG-IK"]["rpe"] for r in ok]
            line += (f" {gmean(va):.2f} / {max(va):.2f} / {gmean(vr):.2f} / "
                     f"{gmean([r['variants'][v]['yaw'] for r in ok]):.2f}"
                     f"{'' if len(ok) == len(rs) else f' ({len(rs) - len(ok)} failed)'} |")
        print(line)
    print(f"\nsequences expected {len(names)}, with both estimators {len(rows)}, "
          f"failed {len(failed)}{': ' + ', '.join(failed) if failed else ''}")
    if a.json:
        json.dump({"rows": rows, "failed": failed}, open(a.json, "w"), indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
