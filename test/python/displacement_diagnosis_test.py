"""scripts/displacement_diagnosis.py (ctest displacement_diagnosis): on made-up runs with a
known error process, the correlation time and the low-frequency error σ_eff = std · √τ_int come
out as theory says (Gauss-Markov: τ_int = 2τ; white: τ_int = Δt). Needs numpy.

    /usr/bin/python3 test/python/displacement_diagnosis_test.py
"""

import json
import math
import os
import shutil
import subprocess
import sys
import tempfile
import unittest

import numpy as np

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
SCRIPT = os.path.join(ROOT, "scripts", "displacement_diagnosis.py")
DT = 0.05  # 20 Hz measurements
SIGMA = 0.02


def write_run(root, name, error):
    d = os.path.join(root, "runs", name, name, "FG-IKD")
    os.makedirs(d)
    n = len(error)
    t_end = (np.arange(n) * DT * 1e9 + 1e9).astype(np.int64)
    true = np.tile([0.5, 0.1, 0.0], (n, 1))
    cols = {"t_start_ns": t_end - 1000000000, "t_end_ns": t_end, "has_truth": np.ones(n)}
    for k, c in enumerate("xyz"):
        cols["net_" + c] = true[:, k] + error[:, k]
        cols["true_" + c] = true[:, k]
        cols["sigma_" + c] = np.full(n, SIGMA)
    cols["yaw_rate_true"] = np.zeros(n)
    with open(os.path.join(d, "displacements.csv"), "w") as f:
        f.write(",".join(cols) + "\n")
        for i in range(n):
            f.write(",".join(repr(float(v[i])) if k != "t_start_ns" and k != "t_end_ns"
                             else str(int(v[i])) for k, v in cols.items()) + "\n")


def gauss_markov(rng, n, tau):
    a = math.exp(-DT / tau)
    e = np.zeros((n, 3))
    for i in range(1, n):
        e[i] = a * e[i - 1] + math.sqrt(1 - a * a) * SIGMA * rng.standard_normal(3)
    return e


class DisplacementDiagnosisTest(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.mkdtemp(prefix="vikd_diag_")

    def tearDown(self):
        shutil.rmtree(self.tmp, ignore_errors=True)

    def diagnose(self):
        out = os.path.join(self.tmp, "d.json")
        subprocess.run([sys.executable, SCRIPT, self.tmp, "--json", out], check=True,
                       capture_output=True, text=True)
        with open(out) as f:
            return json.load(f)

    def test_gauss_markov_error(self):
        rng = np.random.default_rng(3)
        for s in range(4):
            write_run(self.tmp, "flat_%d" % s, gauss_markov(rng, 6000, tau=1.0))
        d = self.diagnose()
        for k in range(3):
            self.assertAlmostEqual(d["integrated_correlation_time_median_s"][k], 2.0, delta=0.5)
            self.assertAlmostEqual(d["sigma_eff_median_m_per_sqrt_s"][k],
                                   SIGMA * math.sqrt(2.0), delta=0.15 * SIGMA * math.sqrt(2.0))

    def test_white_error(self):
        rng = np.random.default_rng(4)
        for s in range(2):
            write_run(self.tmp, "soft_%d" % s, SIGMA * rng.standard_normal((4000, 3)))
        d = self.diagnose()
        for k in range(3):
            self.assertAlmostEqual(d["sigma_eff_median_m_per_sqrt_s"][k], SIGMA * math.sqrt(DT),
                                   delta=0.15 * SIGMA * math.sqrt(DT))


if __name__ == "__main__":
    unittest.main()
