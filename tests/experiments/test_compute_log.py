"""The compute log keeps the minutes of a command killed with its process."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from experiments import compute_log, results
from experiments.compute_log import finished, timed

ROOT = Path(__file__).resolve().parents[2]
ARGS = ["pretrain", "--out", "runs/bc"]


def _rows(out: Path) -> list[dict]:
    return [json.loads(line) for line in (out / "compute.jsonl").read_text().splitlines()]


def test_a_finished_command_logs_one_row_and_counts_as_finished(tmp_path):
    out = tmp_path / "out"
    with timed(out, "pretrain", "runs/bc", args=ARGS):
        time.sleep(0.05)
    (row,) = _rows(out)
    assert row["command"] == "pretrain" and row["out"] == "runs/bc" and row["args"] == ARGS
    assert row["seconds"] >= 0.0 and "interrupted" not in row
    assert finished(out) == {tuple(ARGS)}
    assert not list((out / compute_log.RUNNING).iterdir())  # nothing left running


def test_a_command_that_raises_is_logged_as_interrupted_and_not_finished(tmp_path):
    out = tmp_path / "out"
    with pytest.raises(subprocess.CalledProcessError), timed(out, "pretrain", None, args=ARGS):
        raise subprocess.CalledProcessError(1, "toolkit")
    (row,) = _rows(out)
    assert row["interrupted"] is True and finished(out) == set()


def test_a_killed_process_leaves_its_minutes_for_the_next_command(tmp_path):
    out = tmp_path / "out"
    script = (
        "import sys, time; from pathlib import Path; from experiments import compute_log as c\n"
        "c.HEARTBEAT = 0.05\n"
        f"with c.timed(Path({str(out)!r}), 'pretrain', None, args={ARGS!r}):\n"
        "    time.sleep(60)\n"
    )
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    child = subprocess.Popen([sys.executable, "-c", script], env=env, cwd=ROOT)
    running = out / compute_log.RUNNING
    deadline = time.monotonic() + 30
    seconds = 0.0
    while seconds < 0.3 and time.monotonic() < deadline:  # until a heartbeat has written
        for path in running.glob("*.json") if running.exists() else ():
            try:
                seconds = json.loads(path.read_text())["seconds"]
            except (OSError, json.JSONDecodeError, KeyError):
                pass
        time.sleep(0.05)
    assert seconds >= 0.3, "the child never wrote its heartbeat"
    assert compute_log.recover(out) == 0  # its process still runs: not taken
    os.kill(child.pid, signal.SIGKILL)
    child.wait()
    assert not (out / "compute.jsonl").exists()  # the killed command logged nothing itself
    with timed(out, "eval", "eval/bc-0/train"):
        pass
    killed, ev = _rows(out)
    assert killed["command"] == "pretrain" and killed["interrupted"] is True
    assert killed["args"] == ARGS and killed["seconds"] >= 0.3
    assert ev["command"] == "eval" and "interrupted" not in ev
    assert finished(out) == set()  # the killed command runs again
    assert results.compute_spent(out)["pretrain"] == pytest.approx(killed["seconds"] / 60)
    assert not list(running.iterdir())
