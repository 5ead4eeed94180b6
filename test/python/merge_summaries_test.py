"""scripts/merge_summaries.py (ctest merge_summaries): merging vikd_run summaries gives
vikd_run's own columns. Standard library only, so it runs without torch; the checks that run
vikd_run on the shipped sample are skipped when VIKD_BUILD_DIR has no apps/vikd_run.

    VIKD_BUILD_DIR=build /usr/bin/python3 test/python/merge_summaries_test.py
"""

import json
import os
import shutil
import subprocess
import sys
import tempfile
import unittest

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
MERGE = os.path.join(ROOT, "scripts", "merge_summaries.py")
BUILD = os.environ.get("VIKD_BUILD_DIR", os.path.join(ROOT, "build"))
VIKD_RUN = os.path.join(BUILD, "apps", "vikd_run")
SAMPLE = os.path.join(ROOT, "data", "sequences", "slippery_30s")


def read(path):
    with open(path) as f:
        return f.read()


def stats(rmse):
    return {"rmse": rmse, "mean": rmse, "median": rmse, "std": 0, "min": rmse, "max": rmse,
            "n": 10}


class TempDirTest(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.mkdtemp(prefix="vikd_merge_")

    def tearDown(self):
        shutil.rmtree(self.tmp, ignore_errors=True)

    def merge(self, *args):
        return subprocess.run([sys.executable, MERGE, *args], capture_output=True, text=True)

    def write_summary(self, name, results, rpe_delta_m=5):
        os.makedirs(os.path.join(self.tmp, name))
        with open(os.path.join(self.tmp, name, "summary.json"), "w") as f:
            json.dump({"rpe_delta_m": rpe_delta_m, "results": results}, f)
        return os.path.join(self.tmp, name)


class FixtureTest(TempDirTest):
    def test_cells_failed_missing_and_errors(self):
        a = self.write_summary("a", [
            {"sequence": "s1", "preset": "FG-IK", "ok": True, "ape": stats(0.012345),
             "rpe": stats(0.5), "realtime_factor": 41.25, "update_ms_median": 1.5},
            {"sequence": "s1", "preset": "EKF-IK", "ok": False, "error": "boom",
             "realtime_factor": 0, "update_ms_median": None}])
        b = self.write_summary("b", [
            {"sequence": "s2", "preset": "FG-IK", "ok": True, "realtime_factor": 1234.5,
             "update_ms_median": 0.5}])  # no ground truth: no ape / rpe
        out = os.path.join(self.tmp, "merged")
        r = self.merge("--out", out, a, os.path.join(b, "summary.json"))
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertEqual(read(os.path.join(out, "summary.md")).splitlines(), [
            "| sequence | FG-IK APE [m] | EKF-IK APE [m] | FG-IK RPE 5 m [m] | "
            "EKF-IK RPE 5 m [m] | FG-IK RTF | EKF-IK RTF |",
            "|---|---|---|---|---|---|---|",
            "| s1 | 0.0123 | failed | 0.5 | failed | 41.2 | failed |",
            "| s2 | n/a | - | n/a | - | 1.23e+03 | - |"])
        merged = json.loads(read(os.path.join(out, "summary.json")))
        self.assertEqual([(x["sequence"], x["preset"]) for x in merged["results"]],
                         [("s1", "FG-IK"), ("s1", "EKF-IK"), ("s2", "FG-IK")])
        self.assertEqual(merged["results"][1]["error"], "boom")
        self.assertEqual(len(merged["merged_from"]), 2)

        r = self.merge("--out", out, a, a)
        self.assertEqual(r.returncode, 1)
        self.assertIn("s1 / FG-IK is also in", r.stderr)
        self.assertEqual(self.merge("--out", out, "--duplicates=last", a, a).returncode, 0)
        c = self.write_summary("c", [], rpe_delta_m=2)
        r = self.merge("--out", out, a, c)
        self.assertEqual(r.returncode, 1)
        self.assertIn("rpe_delta_m 2 differs", r.stderr)
        r = self.merge("--out", out, os.path.join(self.tmp, "nowhere"))
        self.assertEqual(r.returncode, 1)
        self.assertIn("no summary.json", r.stderr)


@unittest.skipUnless(os.access(VIKD_RUN, os.X_OK), f"{VIKD_RUN} not built")
class VikdRunMergeTest(TempDirTest):
    """Two vikd_run invocations on the shipped sample (as two array tasks would), merged."""

    def vikd_run(self, name, presets):
        out = os.path.join(self.tmp, name)
        r = subprocess.run([VIKD_RUN, f"--sequence={SAMPLE}", f"--estimators={presets}",
                            f"--out={out}", "--plots=false", "--progress=off"],
                           capture_output=True, text=True)
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertNotIn("\r", r.stderr)
        return out

    def test_merge_of_two_runs(self):
        a = self.vikd_run("task_0", "EKF-IK")
        b = self.vikd_run("task_1", "EKF-ID")
        # One input: vikd_run's own files, byte for byte (summary.md) and row for row.
        one = os.path.join(self.tmp, "one")
        r = self.merge("--out", one, a)
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertEqual(read(os.path.join(one, "summary.md")),
                         read(os.path.join(a, "summary.md")))
        summary_a = json.loads(read(os.path.join(a, "summary.json")))
        merged_one = json.loads(read(os.path.join(one, "summary.json")))
        self.assertEqual(merged_one["results"], summary_a["results"])
        self.assertEqual(merged_one["rpe_delta_m"], summary_a["rpe_delta_m"])
        # Two inputs: both presets side by side in one row, the rows of both files.
        both = os.path.join(self.tmp, "both")
        r = self.merge("--out", both, a, b)
        self.assertEqual(r.returncode, 0, r.stderr)
        summary_b = json.loads(read(os.path.join(b, "summary.json")))
        merged = json.loads(read(os.path.join(both, "summary.json")))
        self.assertEqual(merged["results"], summary_a["results"] + summary_b["results"])
        md = read(os.path.join(both, "summary.md")).splitlines()
        self.assertEqual(len(md), 3)
        self.assertTrue(md[0].startswith("| sequence | EKF-IK APE [m] | EKF-ID APE [m] |"))
        def cells(line):
            return line.strip("| ").split(" | ")

        row_a = cells(read(os.path.join(a, "summary.md")).splitlines()[2])
        row_b = cells(read(os.path.join(b, "summary.md")).splitlines()[2])
        row = cells(md[2])
        self.assertEqual(row, [row_a[0], row_a[1], row_b[1], row_a[2], row_b[2], row_a[3],
                               row_b[3]])


if __name__ == "__main__":
    unittest.main(verbosity=2)
