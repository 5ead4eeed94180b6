"""train.py with two processes (DistributedDataParallel, gloo on the CPU), as torchrun starts
them: the processes are started here with torchrun's environment (MASTER_ADDR, MASTER_PORT,
WORLD_SIZE, RANK, LOCAL_RANK), so the test does not depend on the launcher. Rank 0 writes the
outputs and they record the two processes."""

import json
import os
import shutil
import socket
import subprocess
import sys
import tempfile
import unittest

import torch.distributed

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
sys.path.insert(0, os.path.join(ROOT, "apps", "train"))

import synthetic  # noqa: E402

TRAIN = os.path.join(ROOT, "apps", "train", "train.py")


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@unittest.skipUnless(torch.distributed.is_available() and torch.distributed.is_gloo_available(),
                     "torch.distributed with gloo not available")
class DistributedTrainingTest(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.mkdtemp(prefix="vikd_pyddp_")

    def tearDown(self):
        shutil.rmtree(self.tmp, ignore_errors=True)

    def test_two_processes_train_and_rank0_writes(self):
        data = os.path.join(self.tmp, "data")
        for s in range(3):
            sim = synthetic.simulate(300 + s, duration_s=8.0)
            synthetic.write_training_format(sim, os.path.join(data, f"d{s}"), f"d{s}")
        out = os.path.join(self.tmp, "out")
        port = str(free_port())
        procs = []
        for rank in range(2):
            env = dict(os.environ, MASTER_ADDR="127.0.0.1", MASTER_PORT=port, WORLD_SIZE="2",
                       RANK=str(rank), LOCAL_RANK=str(rank), OMP_NUM_THREADS="1")
            procs.append(subprocess.Popen(
                [sys.executable, TRAIN, "--data", data, "--out", out, "--epochs", "2",
                 "--mse_epochs", "1", "--width", "4", "--batch", "32", "--seed", "2",
                 "--val_fraction", "0.34", "--test_fraction", "0.0", "--no_export"],
                env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True))
        outputs = [p.communicate(timeout=600)[0] for p in procs]
        for p, text in zip(procs, outputs):
            self.assertEqual(p.returncode, 0, text)
        self.assertIn("2 processes", outputs[0])
        self.assertNotIn("epoch", outputs[1])  # rank 1 logs nothing
        with open(os.path.join(out, "history.json")) as f:
            history = json.load(f)
        self.assertEqual([h["phase"] for h in history], ["mse", "nll"])
        with open(os.path.join(out, "evaluation.json")) as f:
            record = json.load(f)
        self.assertEqual(record["training"]["processes"], 2)
        self.assertTrue(os.path.isfile(os.path.join(out, "best.pt")))


if __name__ == "__main__":
    unittest.main()
