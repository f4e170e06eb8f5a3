"""failures: each failed flight sorted by where it ended (toolkit.eval.metrics.failure, tested
in tests/eval), from an evaluation's records and trajectories. Nothing is flown."""

import json

import pytest

from experiments import failures
from toolkit.sim.families import sample_scene

SCENE = sample_scene("walls", 0)  # bounds (-10, -6, 0.2) to (10, 6, 5)


def _ep(success=False, timeout=False, oob=False, index=0, row="heldout/walls"):
    return {"row": row, "index": index, "success": success, "timeout": timeout,
            "out_of_bounds": oob, "collision": not success and not timeout}  # fmt: skip


def test_sorted_failures_counts_each_row_and_the_climb(tmp_path, monkeypatch):
    monkeypatch.setattr(failures, "SUITES", ("heldout",))
    monkeypatch.setattr(failures, "suite_rows", lambda suite, n: {"heldout/walls": [SCENE] * n})
    where = tmp_path / "eval" / "arm-1" / "heldout"
    where.mkdir(parents=True)
    eps = [_ep(success=True, index=0), _ep(oob=True, index=1), _ep(index=2)]
    paths = {"heldout/walls#0": [[-9, 0, 2], [9, 0, 2]],
             "heldout/walls#1": [[-9, 0, 2], [-5, 0, 4], [-3, 0, 5.0]],  # climbed 3 m, out
             "heldout/walls#2": [[-9, 0, 2], [-5, 0, 3]]}  # fmt: skip
    (where / "results.json").write_text(json.dumps({"episodes": eps}))
    (where / "trajectories.json").write_text(json.dumps(paths))
    row = failures.sorted_failures(tmp_path, "arm", 1)["heldout/walls"]
    assert row["episodes"] == 3 and row["failed"] == 2
    assert (row["ceiling"], row["obstacle"], row["sides"], row["timeout"]) == (1, 1, 0, 0)
    assert row["climb_m"] == pytest.approx(2.0)  # the median of 3 m and 1 m
