"""torchrun with 2 CPU processes (gloo): each trains on its half of every batch."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import policy
from stack.train.metrics import read_metrics
from tests.stack.train.conftest import write_config

REPO = Path(__file__).resolve().parents[3]


def _rank_logs(root: Path) -> str:
    """Every rank's stderr as torchrun kept it (the launcher's own stderr hides them)."""
    parts = [f"\n--- {f.relative_to(root)} ---\n{f.read_text()[-1500:]}"
             for f in sorted(root.rglob("stderr.log"))]
    return "".join(parts)


def test_two_processes_train_one_model(dataset, tmp_path):
    cfg = write_config(tmp_path / "train.yaml", steps=2, checkpoint_every=2)
    cmd = [
        sys.executable,
        "-m",
        "torch.distributed.run",
        "--standalone",
        "--nproc_per_node",
        "2",
        "--log-dir",  # each rank's own output, to say which one failed and why
        str(tmp_path / "ranks"),
        "--tee",
        "3",
        str(REPO / "tests/stack/train/ddp_child.py"),
        "--data",
        str(dataset),
        "--config",
        str(cfg),
        "--out",
        str(tmp_path / "out"),
        "--no-progress",
    ]
    env = {**os.environ, "PYTHONPATH": str(REPO), "OMP_NUM_THREADS": "1"}
    r = subprocess.run(cmd, cwd=tmp_path, env=env, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr[-2000:] + _rank_logs(tmp_path / "ranks")
    assert r.stdout.count("trained to step 2") == 1  # rank 0 alone reports and writes
    assert [row["step"] for row in read_metrics(tmp_path / "out")] == [1, 2]
    p = policy.load(tmp_path / "out" / "final")
    assert p.meta["world_size"] == 2 and p.meta["device"].startswith("2 x CPU")
