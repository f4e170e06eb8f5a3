"""kill -9 in the middle of pretrain, warm-start and finetune, then resume: the run ends
bit-identical to one that was never interrupted."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import torch
from safetensors.torch import load_file

from toolkit.agents import checkpoint as ck

ROOT = Path(__file__).resolve().parents[2]


def _child(stage: str, data: Path, out: Path, init: Path | None) -> list[str]:
    cmd = [sys.executable, "-m", "tests.agents.resume_child", stage, str(data), str(out)]
    return cmd + ([str(init)] if init else [])


def _run(stage, data, out, init=None) -> None:
    done = subprocess.run(_child(stage, data, out, init), cwd=ROOT, capture_output=True, text=True)
    assert done.returncode == 0, done.stderr[-2000:]


def _kill_after_first_checkpoint(stage, data, out, init=None) -> int:
    """Start the stage, SIGKILL it once a checkpoint is on disk; the step it died after."""
    proc = subprocess.Popen(
        _child(stage, data, out, init), cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE
    )
    meta = out / ck.CHECKPOINT / "meta.json"
    deadline = time.time() + 300
    while not meta.exists():
        if proc.poll() is not None:
            pytest.fail(f"{stage} ended before the kill: {proc.stderr.read().decode()[-2000:]}")
        assert time.time() < deadline
        time.sleep(0.02)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    saved = json.loads(meta.read_text())
    return saved.get("step", saved.get("env_steps"))


def _weights(run: Path) -> dict[str, dict[str, torch.Tensor]]:
    return {p.name: load_file(str(p)) for p in sorted(run.glob("*.safetensors"))}


def _rows(run: Path) -> list[dict]:  # timing is the one thing allowed to differ
    return [{k: v for k, v in r.items() if "per_s" not in k} for r in ck.read_metrics(run)]


def _check_resume(stage, data, tmp_path, init=None) -> Path:
    full, part = tmp_path / f"{stage}-full", tmp_path / f"{stage}-part"
    _run(stage, data, full, init)
    total = json.loads((full / ck.CHECKPOINT / "meta.json").read_text())
    killed_at = _kill_after_first_checkpoint(stage, data, part, init)
    assert 0 < killed_at < total.get("step", total.get("env_steps")), "the kill came too late"
    _run(stage, data, part, init)
    a, b = _weights(full), _weights(part)
    assert a.keys() == b.keys() and "actor.safetensors" in a
    for name in a:
        assert a[name].keys() == b[name].keys(), name
        assert all(torch.equal(a[name][k], b[name][k]) for k in a[name]), name
    assert _rows(full) == _rows(part) and _rows(full)
    return full


@pytest.fixture(scope="module")
def resumed_bc(tiny_dataset, tmp_path_factory) -> Path:
    """The pretrain check; its uninterrupted run starts the warm-start check."""
    return _check_resume("pretrain", tiny_dataset, tmp_path_factory.mktemp("bc"))


@pytest.fixture(scope="module")
def resumed_ws(tiny_dataset, resumed_bc, tmp_path_factory) -> Path:
    return _check_resume("warmstart", tiny_dataset, tmp_path_factory.mktemp("ws"), resumed_bc)


def test_pretrain_resumes_bit_identical_after_kill_9(resumed_bc):
    assert (resumed_bc / "actor.safetensors").exists()


def test_warmstart_resumes_bit_identical_after_kill_9(resumed_ws):
    assert (resumed_ws / "critic.safetensors").exists()


def test_finetune_resumes_bit_identical_after_kill_9(tiny_dataset, resumed_ws, tmp_path):
    _check_resume("finetune", tiny_dataset, tmp_path, resumed_ws)
