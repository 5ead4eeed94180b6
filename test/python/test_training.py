"""Tests of the training pipeline (apps/train). Run by test/python/run_python_tests.sh:

    VIKD_BUILD_DIR=build /usr/bin/python3 -m unittest discover -s test/python -v

Uses the C++ tools of VIKD_BUILD_DIR when they are built (apps/vikd_export_windows,
test/vikd_learning_tests); the checks that need them are skipped otherwise.
"""

import os
import shutil
import subprocess
import sys
import tempfile
import unittest

import numpy as np
import torch
import yaml

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
sys.path.insert(0, os.path.join(ROOT, "apps", "train"))

import dataset  # noqa: E402
import export  # noqa: E402
import losses  # noqa: E402
import synthetic  # noqa: E402
import train  # noqa: E402
from model import ResNet1D, count_parameters  # noqa: E402

torch.set_num_threads(1)
BUILD = os.environ.get("VIKD_BUILD_DIR", os.path.join(ROOT, "build"))
EXPORTER = os.path.join(BUILD, "apps", "vikd_export_windows")
LEARNING_TESTS = os.path.join(BUILD, "test", "vikd_learning_tests")


def have(path):
    return os.path.isfile(path) and os.access(path, os.X_OK)


class TempDirTest(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.mkdtemp(prefix="vikd_pytest_")

    def tearDown(self):
        shutil.rmtree(self.tmp, ignore_errors=True)


class ModelTest(unittest.TestCase):
    def test_shapes_and_parameter_count(self):
        model = ResNet1D(width=8).eval()
        d, u = model(torch.zeros(5, 6, 400))
        self.assertEqual(tuple(d.shape), (5, 3))
        self.assertEqual(tuple(u.shape), (5, 3))
        # Full ResNet-18 channels 64/128/256/512 with the two linear heads.
        self.assertEqual(count_parameters(ResNet1D(width=64)), 3849222)
        self.assertEqual(count_parameters(ResNet1D(width=16)), 243462)

    def test_seeded_initialisation_is_reproducible(self):
        torch.manual_seed(3)
        a = ResNet1D(width=4).state_dict()
        torch.manual_seed(3)
        b = ResNet1D(width=4).state_dict()
        for k in a:
            self.assertTrue(torch.equal(a[k], b[k]), k)


class LossTest(unittest.TestCase):
    def test_mse(self):
        d = torch.tensor([[1.0, 2.0, 3.0]])
        self.assertAlmostEqual(float(losses.mse_loss(torch.zeros(1, 3), d)), 14.0)

    def test_robust_nll_quadratic_and_linear_branches(self):
        d_hat = torch.zeros(1, 3)
        u = torch.log(torch.tensor([[0.5, 1.0, 2.0]]))
        d = torch.tensor([[0.25, 3.0, -1.0]])  # whitened: 0.5 (quad), 3.0 (linear), -0.5 (quad)
        delta = 1.35
        expected = (float(u.sum()) + 0.5 * 0.25 + (delta * 3.0 - 0.5 * delta ** 2) + 0.5 * 0.25)
        self.assertAlmostEqual(float(losses.robust_gaussian_nll(d_hat, u, d, delta)), expected,
                               places=6)

    def test_nll_equals_gaussian_for_small_errors(self):
        g = torch.Generator().manual_seed(0)
        d_hat = torch.randn(50, 3, generator=g) * 0.1
        u = torch.randn(50, 3, generator=g) * 0.2 - 1.0
        d = d_hat + 0.1 * torch.exp(u) * torch.randn(50, 3, generator=g).clamp(-1, 1)
        gauss = (u + 0.5 * ((d - d_hat) * torch.exp(-u)) ** 2).sum(1).mean()
        self.assertAlmostEqual(float(losses.robust_gaussian_nll(d_hat, u, d)), float(gauss),
                               places=6)


class MixtureTest(unittest.TestCase):
    """The mixture head (docs/learning.md §3 "Modes")."""

    def test_shapes_and_one_mode_is_the_plain_head(self):
        model = ResNet1D(width=4, modes=2).eval()
        d, u, logit = model(torch.zeros(5, 6, 400))
        self.assertEqual((tuple(d.shape), tuple(u.shape), tuple(logit.shape)),
                         ((5, 6), (5, 6), (5, 2)))
        self.assertEqual(len(ResNet1D(width=4)(torch.zeros(2, 6, 400))), 2)
        g = torch.Generator().manual_seed(1)
        d_hat, u, d = (torch.randn(20, 3, generator=g) * 0.3 for _ in range(3))
        for phase in ("mse", "nll"):
            self.assertEqual(float(losses.loss(phase, (d_hat, u), d)),
                             float(losses.mse_loss(d_hat, d) if phase == "mse"
                                   else losses.robust_gaussian_nll(d_hat, u, d)))
        # A one-mode mixture (weight 1) is the robust NLL.
        self.assertAlmostEqual(float(losses.mixture_robust_nll(
            d_hat[:, None], u[:, None], torch.zeros(20, 1), d)),
            float(losses.robust_gaussian_nll(d_hat, u, d)), places=6)

    def test_mixture_nll_known_value(self):
        d = torch.tensor([[0.3, 0.0, 0.0]])
        d_hat = torch.tensor([[[0.3, 0.0, 0.0], [-0.3, 0.0, 0.0]]])
        u = torch.log(torch.full((1, 2, 3), 0.1))
        log_w = torch.log(torch.tensor([[0.25, 0.75]]))
        # mode 0: e = 0, per-mode loss 3 log 0.1; mode 1: z_x = 6 (linear Huber branch).
        m0 = 3 * np.log(0.1)
        m1 = 3 * np.log(0.1) + (1.35 * 6.0 - 0.5 * 1.35 ** 2)
        expected = -np.log(0.25 * np.exp(-m0) + 0.75 * np.exp(-m1))
        self.assertAlmostEqual(float(losses.mixture_robust_nll(d_hat, u, log_w, d)), expected,
                               places=5)

    def test_winner_takes_all_mse(self):
        d = torch.tensor([[1.0, 0.0, 0.0]])
        d_hat = torch.tensor([[[1.0, 0.0, 0.0], [-1.0, 0.0, 0.0]]])
        # The nearest mode (error 0) gets 1 - eps, the other (error 4) eps.
        self.assertAlmostEqual(float(losses.mixture_mse_loss(d_hat, d)),
                               losses.WTA_EPSILON * 4.0, places=6)

    def test_select_modes_follows_the_reference(self):
        d_hat = np.array([[[0.3, 0, 0], [-0.28, 0, 0]]] * 3)
        u = np.log(np.full((3, 2, 3), 0.05))
        log_w = np.log(np.array([[0.8, 0.2]] * 3))
        ref = np.array([[-0.25, 0, 0], [0.27, 0, 0], [0.01, 0, 0]])
        np.testing.assert_array_equal(train.select_modes(d_hat, u, log_w, ref), [1, 0, 0])


class SigmaCalibrationTest(unittest.TestCase):
    def test_scale_restores_68_percent_within_one_sigma(self):
        rng = np.random.default_rng(3)
        n = 20000
        u = np.log(np.full((n, 3), 0.1)) + rng.uniform(-0.5, 0.5, (n, 3))
        true_scale = np.array([2.0, 1.0, 0.5])
        e = rng.standard_normal((n, 3)) * np.exp(u) * true_scale
        d_hat = rng.standard_normal((n, 3))
        s = train.sigma_calibration(d_hat + e, d_hat, u, (-6.0, 1.0))
        np.testing.assert_allclose(s, true_scale, rtol=0.03)
        m = train.metrics(d_hat + e, d_hat, u, np.zeros(3), 1.35, (-6.0, 1.0), s)
        for k in "xyz":
            self.assertAlmostEqual(m["within_1sigma"][k], 0.6827, delta=0.01)
        raw = train.metrics(d_hat + e, d_hat, u, np.zeros(3), 1.35, (-6.0, 1.0))
        self.assertLess(raw["within_1sigma"]["x"], 0.45)  # overconfident before calibration


class RotationTest(unittest.TestCase):
    def test_slerp_matches_axis_angle(self):
        q0 = synthetic.matrix_to_quat(dataset.rot_z(0.2))
        q1 = synthetic.matrix_to_quat(dataset.rot_z(1.0))
        q = dataset.slerp(q0[None], -q1[None], np.array([0.25]))  # sign must not matter
        R = dataset.quat_to_matrix(q)[0]
        np.testing.assert_allclose(R, dataset.rot_z(0.4), atol=1e-12)

    def test_synthetic_rates_are_derivatives_of_the_rotation(self):
        sim = synthetic.simulate(5, duration_s=2.0)
        traj, k, h = sim["trajectory"], 300, 1e-5
        t = (sim["t_ns"][k] - sim["t_ns"][0]) * 1e-9
        R0, R1 = traj.rotation(np.array([t - h])), traj.rotation(np.array([t + h]))
        W = (R0[0].T @ R1[0] - R1[0].T @ R0[0]) / (4 * h)  # skew(omega_B)
        omega_B = np.array([W[2, 1], W[0, 2], W[1, 0]])
        np.testing.assert_allclose(traj.body_rate(np.array([t]))[0], omega_B, atol=1e-6)


def noise_free(seed, duration_s=6.0, rate_hz=400.0):
    return synthetic.simulate(seed, duration_s=duration_s, rate_hz=rate_hz, gyro_noise=0.0,
                              accel_noise=0.0)


class DatasetTest(TempDirTest):
    def load(self, sim, name="s"):
        synthetic.write_training_format(sim, os.path.join(self.tmp, name), name)
        return dataset.load_sequence(os.path.join(self.tmp, name))

    def test_window_known_answer(self):
        """x_k = [H_i^T R(t_k) omega_k, H_i^T R(t_k) f_k] and d = H_i^T (p_j - p_i), biases removed."""
        sim = noise_free(1)
        w = dataset.WindowSet([self.load(sim)], 400, 20)
        self.assertEqual(len(w), (len(sim["t_ns"]) - 1 - 400) // 20 + 1)
        x, d = w.batch([3])
        end = w.ends[3]
        R, Ri = sim["R_W_I"], sim["R_W_I"][end - 400]
        Ht = dataset.rot_z(-dataset.yaw_of(Ri))
        k = np.arange(end - 399, end + 1)
        ref_w = np.einsum("ij,njk,nk->in", Ht, R[k], sim["omega_I"][k])
        ref_a = np.einsum("ij,njk,nk->in", Ht, R[k], sim["f_I"][k])
        np.testing.assert_allclose(x[0, :3], ref_w, atol=1e-5)
        np.testing.assert_allclose(x[0, 3:], ref_a, atol=1e-4)
        np.testing.assert_allclose(d[0], Ht @ (sim["p_I"][end] - sim["p_I"][end - 400]),
                                   atol=1e-6)
        # Gravity is not subtracted.
        self.assertAlmostEqual(float(x[0, 5].mean()), synthetic.G, delta=0.5)

    def test_resampling_of_a_200hz_imu(self):
        fast, slow = noise_free(2, rate_hz=400.0), noise_free(2, rate_hz=200.0)
        wf = dataset.WindowSet([self.load(fast, "fast")], 400, 20)
        ws = dataset.WindowSet([self.load(slow, "slow")], 400, 20)
        self.assertEqual(len(wf), len(ws))
        xf, df = wf.batch([5])
        xs, ds = ws.batch([5])
        np.testing.assert_allclose(ds, df, atol=1e-6)
        self.assertLess(np.abs(xs - xf).max(), 0.1)  # linear interpolation of a 2 Hz gait
        self.assertLess(np.abs(xs - xf).mean(), 0.01)

    def test_windows_over_gaps_are_dropped(self):
        sim = noise_free(3)
        keep = np.ones(len(sim["t_ns"]), bool)
        keep[1000:1040] = False  # 100 ms dropout
        for key in ("t_ns", "gyro", "accel", "p_I", "q_W_I", "b_g", "b_a"):
            sim[key] = sim[key][keep]
        w = dataset.WindowSet([self.load(sim)], 400, 20)
        full = dataset.WindowSet([self.load(noise_free(3), "full")], 400, 20)
        self.assertLess(len(w), len(full) - 15)
        # Samples 999 and 1040 bracket the dropout; no window may span the interval between.
        for e in w.ends:
            self.assertTrue(e <= 999 or e - 400 >= 1040, e)

    def test_augmentation_is_consistent(self):
        sim = noise_free(4)
        w = dataset.WindowSet([self.load(sim)], 400, 20)
        x, d = w.batch([2, 7])
        # Yaw only: input and target rotate about z by the same angle.
        xa, da = w.batch([2, 7], dataset.Augmentation(0, 0, 0, 180), np.random.default_rng(1))
        for b in range(2):
            alpha = np.arctan2(da[b, 1], da[b, 0]) - np.arctan2(d[b, 1], d[b, 0])
            Rz = dataset.rot_z(alpha)
            np.testing.assert_allclose(xa[b, :3], Rz @ x[b, :3], atol=1e-4)
            np.testing.assert_allclose(xa[b, 3:], Rz @ x[b, 3:], atol=1e-4)
            np.testing.assert_allclose(da[b], Rz @ d[b], atol=1e-5)
        # Tilt only: every sample vector is rotated (norms kept), the target changes little.
        xt, dt = w.batch([2], dataset.Augmentation(0, 0, 5.0, 0), np.random.default_rng(2))
        np.testing.assert_allclose(np.linalg.norm(xt[0, 3:], axis=0),
                                   np.linalg.norm(x[0, 3:], axis=0), rtol=1e-5)
        self.assertLess(np.abs(dt - d[:1]).max(), 0.1 * np.linalg.norm(d[0]) + 1e-3)
        # Gyro bias only: a constant vector b in I, seen through H_i^T R(t_k): |x_a - x| = |b|.
        xb, db = w.batch([2], dataset.Augmentation(0.05, 0, 0, 0), np.random.default_rng(3))
        diff = np.linalg.norm(xb[0, :3] - x[0, :3], axis=0)
        self.assertLess(diff.std(), 1e-5)
        self.assertGreater(diff.mean(), 1e-3)
        self.assertLessEqual(diff.mean(), 0.05 * np.sqrt(3) + 1e-6)
        np.testing.assert_allclose(xb[0, 3:], x[0, 3:], atol=1e-6)
        np.testing.assert_allclose(db, d[:1], atol=1e-7)

    def test_split_by_sequence_is_stratified_and_deterministic(self):
        seqs = [dataset.SequenceData(f"{tag}_{i}", [tag], None, None, None, None, None)
                for tag in ("flat", "soft", "slippery") for i in range(10)]
        tr, va, te = dataset.split_by_sequence(seqs, 0.2, 0.1, seed=7)
        self.assertEqual(sorted(tr + va + te), list(range(30)))
        self.assertFalse(set(tr) & set(va) or set(tr) & set(te) or set(va) & set(te))
        for tag in ("flat", "soft", "slippery"):
            self.assertEqual(sum(seqs[i].tag == tag for i in te), 1)
            self.assertEqual(sum(seqs[i].tag == tag for i in va), 2)
        self.assertEqual((tr, va, te), dataset.split_by_sequence(seqs, 0.2, 0.1, seed=7))
        self.assertNotEqual(te, dataset.split_by_sequence(seqs, 0.2, 0.1, seed=8)[2])


@unittest.skipUnless(have(EXPORTER), f"{EXPORTER} not built")
class ExporterCrossCheckTest(TempDirTest):
    """vikd_export_windows (C++ ImuWindowBuffer) and dataset.py build the same windows."""

    def export(self, seed, name, *flags):
        """Simulates a 4 s sequence, exports it with --write_windows; (sim, export dir)."""
        sim = synthetic.simulate(seed, duration_s=4.0)
        seq_dir = os.path.join(self.tmp, "seq")
        synthetic.write_sequence_dir(sim, seq_dir, name, tags=("synthetic",))
        out = os.path.join(self.tmp, "export")
        r = subprocess.run([EXPORTER, f"--sequence={seq_dir}", f"--out={out}",
                            "--write_windows", *flags], capture_output=True, text=True)
        self.assertEqual(r.returncode, 0, r.stderr + r.stdout)
        return sim, os.path.join(out, name)

    def check_windows_agree(self, exp, context=0):
        """The C++ windows, targets and window ends equal dataset.py's."""
        w_cpp = np.load(os.path.join(exp, "windows.npy"))
        d_cpp = np.load(os.path.join(exp, "window_targets.npy"))
        ends = np.load(os.path.join(exp, "window_end_rel_ns.npy"))
        self.assertEqual(w_cpp.shape[1:], (6, 400 + context))
        py = dataset.WindowSet([dataset.load_sequence(exp)], 400, 20, context=context)
        self.assertEqual(len(py), len(ends))
        np.testing.assert_allclose(py.ends * 2.5e6, ends, atol=1)
        x, _ = py.batch(np.arange(len(py)))
        self.assertLess(np.abs(x - w_cpp).max(), 1e-4)
        np.testing.assert_allclose(py.targets(), d_cpp, atol=1e-9)

    def test_cpp_and_python_windows_agree(self):
        sim, exp = self.export(11, "cross")
        samples = np.load(os.path.join(exp, "samples.npy"))
        # The ground truth of B was carried to the IMU frame through T_B_I (lever arm).
        np.testing.assert_allclose(samples[:, 7:10], sim["p_I"], atol=1e-9)
        q = samples[:, 10:14] * np.sign(np.sum(samples[:, 10:14] * sim["q_W_I"], 1))[:, None]
        np.testing.assert_allclose(q, sim["q_W_I"], atol=1e-9)
        np.testing.assert_allclose(samples[:, 1:4], sim["gyro"], atol=1e-12)
        self.check_windows_agree(exp)

    def test_cpp_and_python_windows_agree_with_context(self):
        _, exp = self.export(13, "ctx", "--context_s=0.5")
        self.check_windows_agree(exp, context=200)

    def test_missing_ground_truth_is_an_error(self):
        sim = synthetic.simulate(12, duration_s=2.0)
        seq_dir = os.path.join(self.tmp, "seq")
        synthetic.write_sequence_dir(sim, seq_dir, "nogt")
        os.remove(os.path.join(seq_dir, "groundtruth.csv"))
        r = subprocess.run([EXPORTER, f"--sequence={seq_dir}", f"--out={self.tmp}/o"],
                           capture_output=True, text=True)
        self.assertNotEqual(r.returncode, 0)
        self.assertIn("groundtruth", r.stderr)


class TinyTrainingTest(TempDirTest):
    """A few hundred windows, 2 epochs: the loss decreases, the run is reproducible, the ONNX is
    exported and C++ (OpenCV dnn) reproduces PyTorch on it."""

    def make_data(self):
        data = os.path.join(self.tmp, "data")
        raw = os.path.join(self.tmp, "raw")
        for s in range(4):
            sim = synthetic.simulate(100 + s, duration_s=12.0)
            name = f"syn{s}"
            if have(EXPORTER):
                synthetic.write_sequence_dir(sim, os.path.join(raw, name), name)
            else:
                synthetic.write_training_format(sim, os.path.join(data, name), name)
        if have(EXPORTER):
            r = subprocess.run([EXPORTER, f"--sequence={raw}", f"--out={data}"],
                               capture_output=True, text=True)
            self.assertEqual(r.returncode, 0, r.stderr)
        return data

    extra_args = []  # what a subclass trains differently

    def run_training(self, data, out):
        return train.main(["--data", data, "--out", out, "--epochs", "2", "--width", "8",
                           "--batch", "32", "--seed", "5", "--val_fraction", "0.25",
                           "--test_fraction", "0.25", "--quiet"] + self.extra_args)

    def test_tiny_training_run(self):
        data = self.make_data()
        out = os.path.join(self.tmp, "run1")
        result = self.run_training(data, out)
        h = result["history"]
        self.assertEqual(len(h), 2)
        self.assertLess(h[1]["train_loss"], h[0]["train_loss"])
        # Reproducible with the same seed.
        again = self.run_training(data, os.path.join(self.tmp, "run2"))
        self.assertEqual([e["train_loss"] for e in h], [e["train_loss"] for e in again["history"]])
        # Evaluation runs the no-grad inference kernels, whose float reductions were seen to
        # differ by one ulp between two runs under a parallel ctest; training is bit-exact.
        for a, b in zip([e["val_loss"] for e in h], [e["val_loss"] for e in again["history"]]):
            self.assertAlmostEqual(a, b, delta=1e-12 * max(1.0, abs(a)))

        onnx_path = os.path.join(out, "displacement.onnx")
        self.assertTrue(os.path.isfile(onnx_path))
        with open(os.path.join(out, "model.yaml")) as f:
            meta = yaml.safe_load(f)
        self.assertEqual(meta["samples"], 400)
        self.assertEqual(meta["channels"], ["wx", "wy", "wz", "ax", "ay", "az"])
        self.assertEqual(meta["architecture"]["parameters"], count_parameters(ResNet1D(8)))
        self.assertEqual(len(meta["training"]["sequences"]["train"]), 2)
        test_m = meta["metrics"]["test"]
        self.assertGreater(test_m["windows"], 100)
        for key in ("rmse_m", "zero_motion_rmse_m", "constant_mean_rmse_m"):
            self.assertEqual(set(test_m[key]), {"x", "y", "z"})

        self.check_cpp_reproduces(data, out, meta, modes=1)

    def check_cpp_reproduces(self, data, out, meta, modes, context=0):
        """Reference outputs of the exported (best) model on real validation windows, and the
        C++ test that OpenCV reproduces them."""
        ckpt = torch.load(os.path.join(out, "best.pt"))
        model = ResNet1D(width=8, modes=modes)
        model.load_state_dict(ckpt["state_dict"])
        model.eval()
        val = [dataset.load_sequence(p) for p in dataset.find_sequence_dirs([data])
               if os.path.basename(p) in meta["training"]["sequences"]["val"]]
        x, _ = dataset.WindowSet(val, 400, 20, context=context).batch(np.arange(4))
        with torch.no_grad():
            outputs = model(torch.from_numpy(x))
        x.astype("<f4").tofile(os.path.join(out, "inputs.bin"))
        names = ("expected_displacement.bin", "expected_log_sigma.bin", "expected_mode_logit.bin")
        for name, value in zip(names, outputs):
            value.numpy().astype("<f4").tofile(os.path.join(out, name))
        if not have(LEARNING_TESTS):
            self.skipTest(f"{LEARNING_TESTS} not built: C++ check of the exported model skipped")
        env = dict(os.environ, VIKD_TEST_MODEL_DIR=out)
        r = subprocess.run([LEARNING_TESTS,
                            "--gtest_filter=DisplacementNetwork.ExternalModelMatchesPyTorch"],
                           capture_output=True, text=True, env=env)
        self.assertEqual(r.returncode, 0, r.stdout + r.stderr)
        self.assertIn("[  PASSED  ] 1 test", r.stdout)
        self.assertNotIn("SKIPPED", r.stdout)


class TinyMixtureTrainingTest(TinyTrainingTest):
    """The same tiny run with --modes 2: export with three outputs and `modes: 2`, and C++
    reproduces all of them."""

    extra_args = ["--mse_epochs", "1", "--modes", "2"]

    def test_tiny_training_run(self):
        data = self.make_data()
        out = os.path.join(self.tmp, "run1")
        result = self.run_training(data, out)
        self.assertEqual(len(result["history"]), 2)
        self.assertIn("most_probable_mode", result["evaluation"]["test"])
        with open(os.path.join(out, "model.yaml")) as f:
            meta = yaml.safe_load(f)
        self.assertEqual(meta["modes"], 2)
        self.assertEqual(meta["outputs"]["mode_logit"], ["N", 2])
        self.assertEqual(meta["architecture"]["parameters"],
                         count_parameters(ResNet1D(8, modes=2)))
        self.check_cpp_reproduces(data, out, meta, modes=2)


class TinyContextTrainingTest(TinyTrainingTest):
    """The same tiny run with --context_s 0.5: model.yaml carries context_s, the ONNX input has
    600 columns, and C++ loads it and reproduces its outputs."""

    extra_args = ["--mse_epochs", "1", "--context_s", "0.5"]

    def test_tiny_training_run(self):
        data = self.make_data()
        out = os.path.join(self.tmp, "run1")
        self.assertEqual(len(self.run_training(data, out)["history"]), 2)
        with open(os.path.join(out, "model.yaml")) as f:
            meta = yaml.safe_load(f)
        self.assertEqual(meta["context_s"], 0.5)
        self.assertEqual(meta["input"]["shape"], ["N", 6, 600])
        self.check_cpp_reproduces(data, out, meta, modes=1, context=200)


class ContextTest(TempDirTest):
    load = DatasetTest.load

    def test_context_widens_the_input_and_keeps_the_target(self):
        """With context c the input is [t_i - c, t_j] in H_i; the target stays H_i^T (p_j - p_i)."""
        sim = noise_free(2)
        seq = self.load(sim)
        plain = dataset.WindowSet([seq], 400, 20, min_history=200)
        wide = dataset.WindowSet([seq], 400, 20, context=200)
        np.testing.assert_array_equal(plain.ends, wide.ends)
        self.assertEqual(plain.ends[0], 600)
        x0, d0 = plain.batch([2])
        x1, d1 = wide.batch([2])
        self.assertEqual(x0.shape, (1, 6, 400))
        self.assertEqual(x1.shape, (1, 6, 600))
        np.testing.assert_array_equal(d0, d1)
        np.testing.assert_allclose(x1[:, :, 200:], x0, rtol=0, atol=0)
        end = wide.ends[2]
        Ht = dataset.rot_z(-dataset.yaw_of(sim["R_W_I"][end - 400]))
        k = np.arange(end - 599, end + 1)
        ref_w = np.einsum("ij,njk,nk->in", Ht, sim["R_W_I"][k], sim["omega_I"][k])
        np.testing.assert_allclose(x1[0, :3], ref_w, atol=1e-5)
        np.testing.assert_allclose(d1[0], Ht @ (sim["p_I"][end] - sim["p_I"][end - 400]),
                                   atol=1e-6)

    def test_context_is_written_to_model_yaml(self):
        args = train.parse_args(["--data", "d", "--out", "o", "--context_s", "1",
                                 "--min_history_s", "0.5"])
        self.assertEqual(train.history(args), (400, 200))
        with self.assertRaises(SystemExit):
            train.parse_args(["--data", "d", "--out", "o", "--context_s", "-1"])
        doc = export.model_yaml(ResNet1D(width=8), 400, 1.0, context_s=1.0)
        self.assertEqual(doc["input"]["shape"], ["N", 6, 800])
        self.assertEqual(doc["context_s"], 1.0)
        self.assertNotIn("context_s", export.model_yaml(ResNet1D(width=8), 400, 1.0))


class LearningRateTest(unittest.TestCase):
    def test_constant_is_the_flag_and_cosine_spans_the_epochs(self):
        args = train.parse_args(["--data", "d", "--out", "o", "--lr", "1e-3", "--epochs", "11"])
        self.assertEqual([train.learning_rate(e, args) for e in (0, 5, 10)], [1e-3] * 3)
        args = train.parse_args(["--data", "d", "--out", "o", "--lr", "1e-3", "--epochs", "11",
                                 "--lr_schedule", "cosine", "--lr_min", "1e-5"])
        self.assertAlmostEqual(train.learning_rate(0, args), 1e-3)
        self.assertAlmostEqual(train.learning_rate(5, args), 0.5 * (1e-3 + 1e-5))
        self.assertAlmostEqual(train.learning_rate(10, args), 1e-5)
        rates = [train.learning_rate(e, args) for e in range(11)]
        self.assertTrue(all(a > b for a, b in zip(rates, rates[1:])))


class BackwardOversampleTest(unittest.TestCase):
    def test_weights(self):
        d = np.array([[-0.3, 0, 0], [-0.05, 0, 0], [0.0, 0, 0], [0.4, 0, 0]])
        self.assertIsNone(train.backward_weights(d, 1.0))  # off: the uniform permutation
        w = train.backward_weights(d, 4.0)
        np.testing.assert_allclose(w, np.array([4, 1, 1, 1]) / 7.0)  # -0.05 is not < -0.05
        with self.assertRaises(SystemExit):
            train.backward_weights(d, 0.0)

    def test_epoch_sample_draws_backward_windows_k_times_as_often(self):
        targets = np.zeros((1000, 3))
        targets[:100, 0] = -0.3  # 10 % backward

        class Windows:
            def __len__(self):
                return len(targets)

            def targets(self):
                return targets

        class Dist:
            enabled = False

        args = train.parse_args(["--data", "x", "--out", "y", "--windows_per_epoch", "20000",
                                 "--backward_oversample", "4"])
        runner = train.EpochRunner(args, None, None, Windows(), None,
                                   np.random.default_rng(0), Dist(), None)
        order = runner.order(0)
        self.assertEqual(len(order), 1000)  # windows_per_epoch is capped by the set size
        frac = np.mean(order < 100)
        self.assertAlmostEqual(frac, 0.4 / 1.3, delta=0.05)  # 4*100 / (4*100 + 900)


if __name__ == "__main__":
    unittest.main()
