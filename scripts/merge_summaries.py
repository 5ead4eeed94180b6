#!/usr/bin/python3
"""Merges the summary.json files of many vikd_run output folders into one summary.md and
summary.json with the same columns as vikd_run's (docs/formats.md "Run outputs"), e.g. the
OUT folders of a Slurm array job (docs/scaling.md):

    /usr/bin/python3 scripts/merge_summaries.py --out sweep/merged sweep/task_*/

Arguments are OUT folders (their summary.json) or summary.json files. Sequences and presets
keep the order in which they first appear. Every input must have the same rpe_delta_m (the RPE
columns would mean different things otherwise), and a (sequence, preset) pair may appear once
unless --duplicates=last. A pair no input ran is "-" in summary.md and absent from
summary.json. Standard library only. Exit status 0 on success, 1 on bad input.
"""

import argparse
import json
import os
import sys


class MergeError(Exception):
    pass


def summary_path(arg):
    path = os.path.join(arg, "summary.json") if os.path.isdir(arg) else arg
    if not os.path.isfile(path):
        raise MergeError(f"{arg}: no summary.json")
    return path


def load(path):
    try:
        with open(path) as f:
            summary = json.load(f)
    except (OSError, ValueError) as e:
        raise MergeError(f"{path}: cannot read: {e}") from e
    if not isinstance(summary, dict) or not isinstance(summary.get("results"), list):
        raise MergeError(f"{path}: not a vikd_run summary.json (no 'results' list)")
    for row in summary["results"]:
        if not isinstance(row, dict) or "sequence" not in row or "preset" not in row:
            raise MergeError(f"{path}: a result without 'sequence' and 'preset'")
    return summary


def merge(paths, duplicates="error"):
    """The merged summary.json object, the sequences and the presets in first-seen order."""
    rpe_delta, rows, where = None, {}, {}
    sequences, presets = [], []
    for i, path in enumerate(paths):
        summary = load(path)
        delta = summary.get("rpe_delta_m")
        if i == 0:
            rpe_delta = delta
        elif delta != rpe_delta:
            raise MergeError(f"{path}: rpe_delta_m {delta} differs from {rpe_delta} of "
                             f"{paths[0]}")
        for row in summary["results"]:
            key = (row["sequence"], row["preset"])
            if key in rows and duplicates == "error":
                raise MergeError(f"{path}: {key[0]} / {key[1]} is also in {where[key]} "
                                 "(--duplicates=last keeps the later one)")
            rows[key], where[key] = row, path
            if key[0] not in sequences:
                sequences.append(key[0])
            if key[1] not in presets:
                presets.append(key[1])
    results = [rows[(s, p)] for s in sequences for p in presets if (s, p) in rows]
    merged = {"rpe_delta_m": rpe_delta, "results": results, "merged_from": list(paths)}
    return merged, sequences, presets


def num(value, missing="null"):
    """vikd_run's table numbers: 3 significant digits (C++ setprecision(3))."""
    if value is None:
        return missing
    return "%.3g" % value


def markdown(merged, sequences, presets):
    """summary.md of vikd_run (src/runner/batch.cc SummaryMarkdown), cell for cell."""
    rows = {(r["sequence"], r["preset"]): r for r in merged["results"]}
    delta = merged["rpe_delta_m"]
    delta_text = "%.6g" % delta if delta is not None else "null"
    head = ["sequence"] + [f"{p} APE [m]" for p in presets] + \
        [f"{p} RPE {delta_text} m [m]" for p in presets] + [f"{p} RTF" for p in presets]
    lines = ["| " + " | ".join(head) + " |", "|---|" + "---|" * (3 * len(presets))]

    def metric(row, key):
        if row is None:
            return "-"
        if key in row:
            return num(row[key].get("rmse"), "n/a")
        return "n/a" if row.get("ok") else "failed"

    for s in sequences:
        cells = [rows.get((s, p)) for p in presets]
        line = [s] + [metric(r, "ape") for r in cells] + [metric(r, "rpe") for r in cells]
        line += ["-" if r is None else (num(r.get("realtime_factor")) if r.get("ok")
                                        else "failed") for r in cells]
        lines.append("| " + " | ".join(line) + " |")
    return "\n".join(lines) + "\n"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("inputs", nargs="+", help="vikd_run OUT folders or summary.json files")
    ap.add_argument("--out", required=True, help="folder for the merged summary.{md,json}")
    ap.add_argument("--duplicates", choices=("error", "last"), default="error",
                    help="a (sequence, preset) pair in several inputs: fail, or keep the last")
    args = ap.parse_args(argv)
    try:
        paths = [summary_path(a) for a in args.inputs]
        merged, sequences, presets = merge(paths, args.duplicates)
    except MergeError as e:
        print(f"merge_summaries.py: {e}", file=sys.stderr)
        return 1
    os.makedirs(args.out, exist_ok=True)
    with open(os.path.join(args.out, "summary.md"), "w") as f:
        f.write(markdown(merged, sequences, presets))
    with open(os.path.join(args.out, "summary.json"), "w") as f:
        json.dump(merged, f, indent=2)
        f.write("\n")
    failed = sum(1 for r in merged["results"] if not r.get("ok"))
    print(f"merged {len(paths)} summaries: {len(sequences)} sequences x {len(presets)} presets, "
          f"{len(merged['results'])} runs ({failed} failed) -> {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
