"""scripts/ratio_table.py (ctest ratio_table): geometric means of ratios per terrain, the worst
single-sequence APE ratio, and failed sequences named, never dropped. Standard library only.

    /usr/bin/python3 test/python/ratio_table_test.py
"""

import json
import math
import os
import shutil
import subprocess
import sys
import tempfile
import unittest

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
SCRIPT = os.path.join(ROOT, "scripts", "ratio_table.py")


class RatioTableTest(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.mkdtemp(prefix="vikd_ratio_")

    def tearDown(self):
        shutil.rmtree(self.tmp, ignore_errors=True)

    def write(self, sequence, preset, ape, rpe):
        d = os.path.join(self.tmp, sequence, sequence.split("@")[0], preset)
        os.makedirs(d, exist_ok=True)
        with open(os.path.join(d, "metrics.json"), "w") as f:
            json.dump({"ape": {"rmse": ape}, "rpe": {"rmse": rpe}}, f)

    def table(self, *columns):
        out = subprocess.run([sys.executable, SCRIPT, self.tmp] + list(columns),
                             capture_output=True, text=True, check=True).stdout
        rows = {}
        for line in out.splitlines()[2:]:
            cells = [c.strip() for c in line.strip("|").split("|")]
            rows[cells[0]] = cells[1:]
        return rows

    def test_geometric_means_and_worst_ratio(self):
        for seq, ape, rpe in (("flat_1", 0.1, 0.2), ("flat_2", 0.4, 0.1)):
            self.write(seq, "EKF-IK", ape, rpe)
            self.write(seq + "@v", "EKF-IKD", ape * (0.5 if seq == "flat_1" else 2.0), rpe * 0.25)
        rows = self.table(":EKF-IK", "v:EKF-IKD")
        self.assertEqual(list(rows), ["flat (2)"])
        ref, col = rows["flat (2)"]
        self.assertEqual(ref, "%.3f / %.3f" % (math.sqrt(0.1 * 0.4), math.sqrt(0.2 * 0.1)))
        # APE ratios 0.5 and 2: geometric mean 1, worst 2; RPE ratio 0.25 on both.
        self.assertEqual(col, "1.00 (2.00) / 0.25")

    def test_missing_run_is_named(self):
        for seq in ("soft_1", "soft_2"):
            self.write(seq, "EKF-IK", 0.1, 0.1)
        self.write("soft_1@v", "EKF-IKD", 0.05, 0.05)
        rows = self.table(":EKF-IK", "v:EKF-IKD", "w:EKF-IKD")
        self.assertEqual(rows["soft (2)"][1], "0.50 (0.50) / 0.50 [failed: soft_2]")
        self.assertEqual(rows["soft (2)"][2], "all failed: soft_1, soft_2")

    def test_bad_column_is_an_error(self):
        result = subprocess.run([sys.executable, SCRIPT, self.tmp, "EKF-IK"],
                                capture_output=True, text=True)
        self.assertEqual(result.returncode, 2)
        self.assertIn("SUFFIX:PRESET", result.stderr)


if __name__ == "__main__":
    unittest.main()
