"""train.py with two processes (DistributedDataParallel, gloo on the CPU), as torchrun starts
them: the processes are started here with torchrun's environment (MASTER_ADDR, MASTER_PORT,
WORLD_SIZE, RANK, LOCAL_RANK), so the test does not depend on the launcher. Rank 0 writes the
outputs and they record the two processes.

Two processes must reach each other over loopback. A preflight (two processes, one
all_reduce, a 60 s limit) tells a machine that cannot do that from a hang in train.py: the test
is skipped, with what the preflight printed, only when the preflight fails."""

import json
import os
import shutil
import socket
import subprocess
import sys
import tempfile
import time
import unittest

import torch.distributed

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
sys.path.insert(0, os.path.join(ROOT, "apps", "train"))

import synthetic  # noqa: E402

TRAIN = os.path.join(ROOT, "apps", "train", "train.py")

PREFLIGHT = """
import datetime, torch, torch.distributed as dist
dist.init_process_group("gloo", timeout=datetime.timedelta(seconds=30))
t = torch.ones(1)
dist.all_reduce(t)
assert t.item() == 2.0, t
dist.destroy_process_group()
print("preflight ok")
"""


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def run_two(argv, workdir, timeout_s):
    """Starts argv as rank 0 and rank 1 of a two-process group on loopback; returns
    (return codes, outputs), None as the code of a process killed at timeout_s. Outputs go to
    files, not pipes: a pipe nobody reads fills and blocks its writer, and with it the other
    rank in the next collective."""
    port = str(free_port())
    procs, logs = [], []
    for rank in range(2):
        # GLOO_SOCKET_IFNAME: loopback, whatever the machine's hostname resolves to.
        env = dict(os.environ, MASTER_ADDR="127.0.0.1", MASTER_PORT=port, WORLD_SIZE="2",
                   RANK=str(rank), LOCAL_RANK=str(rank), OMP_NUM_THREADS="1",
                   GLOO_SOCKET_IFNAME="lo")
        log = open(os.path.join(workdir, f"rank{rank}.log"), "w+")
        logs.append(log)
        procs.append(subprocess.Popen(argv, env=env, stdout=log, stderr=subprocess.STDOUT,
                                      text=True))
    deadline = time.time() + timeout_s
    codes = []
    for p in procs:
        try:
            codes.append(p.wait(timeout=max(1.0, deadline - time.time())))
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait()
            codes.append(None)
    outputs = []
    for log in logs:
        log.seek(0)
        outputs.append(log.read())
        log.close()
    return codes, outputs


@unittest.skipUnless(torch.distributed.is_available() and torch.distributed.is_gloo_available(),
                     "torch.distributed with gloo not available")
class DistributedTrainingTest(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.mkdtemp(prefix="vikd_pyddp_")

    def tearDown(self):
        shutil.rmtree(self.tmp, ignore_errors=True)

    def preflight(self):
        work = os.path.join(self.tmp, "preflight")
        os.makedirs(work)
        codes, outputs = run_two([sys.executable, "-c", PREFLIGHT], work, 60)
        if codes != [0, 0]:
            self.skipTest("two gloo processes cannot reach each other on this machine's "
                          f"loopback (exit codes {codes}); rank 0 printed: "
                          + outputs[0][-600:].replace("\n", " | "))

    def test_two_processes_train_and_rank0_writes(self):
        self.preflight()
        data = os.path.join(self.tmp, "data")
        for s in range(3):
            sim = synthetic.simulate(300 + s, duration_s=8.0)
            synthetic.write_training_format(sim, os.path.join(data, f"d{s}"), f"d{s}")
        out = os.path.join(self.tmp, "out")
        codes, outputs = run_two(
            [sys.executable, TRAIN, "--data", data, "--out", out, "--epochs", "2",
             "--mse_epochs", "1", "--width", "4", "--batch", "32", "--seed", "2",
             "--val_fraction", "0.34", "--test_fraction", "0.0", "--no_export",
             "--dist_timeout_s", "120"], self.tmp, 300)
        for rank, (code, text) in enumerate(zip(codes, outputs)):
            self.assertEqual(code, 0, f"rank {rank} (None: killed after 300 s):\n{text}")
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
