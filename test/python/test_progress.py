"""The training progress line (apps/train/progress.py) and its use in train.py: drawn in place
on stderr when enabled, and nothing of it when not (the plain log only)."""

import contextlib
import io
import os
import shutil
import sys
import tempfile
import unittest

import torch

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
sys.path.insert(0, os.path.join(ROOT, "apps", "train"))

import progress  # noqa: E402
import synthetic  # noqa: E402
import train  # noqa: E402

torch.set_num_threads(1)


class FakeClock:
    def __init__(self):
        self.now = 100.0

    def __call__(self):
        return self.now


class Tty(io.StringIO):
    def isatty(self):
        return True


class FormatTest(unittest.TestCase):
    def test_durations(self):
        self.assertEqual(progress.format_duration(0), "0:00")
        self.assertEqual(progress.format_duration(125), "2:05")
        self.assertEqual(progress.format_duration(3723), "1:02:03")
        self.assertEqual(progress.format_duration(None), "--:--")
        self.assertEqual(progress.format_duration(float("inf")), "--:--")

    def test_eta_and_epoch_line(self):
        self.assertAlmostEqual(progress.eta(10.0, 0.25), 30.0)
        self.assertIsNone(progress.eta(10.0, 0.0))
        self.assertEqual(progress.render_epoch_line(3, 40, "mse", 0.5, 0.01236, 812.4, 95),
                         "epoch 3/40 [mse]  50 %  loss 0.01236  812 windows/s  ETA 1:35")

    def test_resolve(self):
        self.assertTrue(progress.resolve("on", io.StringIO()))
        self.assertFalse(progress.resolve("off", Tty()))
        self.assertTrue(progress.resolve("auto", Tty()))
        self.assertFalse(progress.resolve("auto", io.StringIO()))


class LineTest(unittest.TestCase):
    def test_redraw_throttle_pad_and_clear(self):
        out, clock = io.StringIO(), FakeClock()
        line = progress.ProgressLine(True, out, min_interval_s=0.5, clock=clock)
        line.draw("long text here")
        clock.now += 0.1
        line.draw("skipped")
        self.assertEqual(out.getvalue(), "\rlong text here")
        clock.now += 0.5
        line.draw("short")
        self.assertEqual(out.getvalue(), "\rlong text here\rshort" + " " * 9)
        line.clear()
        self.assertTrue(out.getvalue().endswith("\r" + " " * 14 + "\r"))
        line.draw("forced", force=True)
        self.assertTrue(out.getvalue().endswith("\rforced"))

    def test_disabled_writes_nothing(self):
        out = io.StringIO()
        line = progress.ProgressLine(False, out)
        line.draw("x", force=True)
        line.clear()
        self.assertEqual(out.getvalue(), "")


class TrainingProgressTest(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.mkdtemp(prefix="vikd_pyprogress_")
        data = os.path.join(self.tmp, "data")
        for s in range(3):
            sim = synthetic.simulate(200 + s, duration_s=8.0)
            synthetic.write_training_format(sim, os.path.join(data, f"p{s}"), f"p{s}")
        self.data = data

    def tearDown(self):
        shutil.rmtree(self.tmp, ignore_errors=True)

    def run_training(self, mode, out):
        err, stdout = io.StringIO(), io.StringIO()
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(stdout):
            train.main(["--data", self.data, "--out", os.path.join(self.tmp, out),
                        "--epochs", "2", "--width", "4", "--batch", "32", "--seed", "1",
                        "--val_fraction", "0.34", "--test_fraction", "0.0", "--no_export",
                        "--progress", mode])
        return err.getvalue(), stdout.getvalue()

    def test_line_on_stderr_only_when_enabled(self):
        err, out = self.run_training("on", "on")
        self.assertIn("\repoch 1/2 [mse]", err)
        self.assertIn("ETA ", err)
        self.assertIn("epoch   2/2 [mse]", out)  # the log lines are unchanged
        self.assertNotIn("\r", out)
        err, out = self.run_training("off", "off")
        self.assertEqual(err, "")
        self.assertNotIn("\r", out)
        self.assertIn("epoch   2/2 [mse]", out)


if __name__ == "__main__":
    unittest.main()
