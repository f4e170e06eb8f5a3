"""Probe v46: a third training cycle from probe v44's `bc-bf16`, seed by seed beside it. The
`toolkit` calls and evaluations are recorded, not run."""

import json

import pytest

from experiments import probe_v46
from tests.experiments.test_probe_v5 import _flag
from tests.experiments.test_probe_v45 import beside_v44, run_beside_v44


def test_each_seed_trains_on_from_its_control_on_the_studys_flights(tmp_path, monkeypatch):
    calls, evals, base, v44, out = run_beside_v44(tmp_path, monkeypatch, probe_v46)
    bcs = [a for _, a in calls if a[0] == "pretrain"]
    assert [_flag(a, "--out") for a in bcs] == [
        str(v44 / "bc-bf16-sK-s0"), str(v44 / "bc-bf16-s0"), str(out / "bc-more2-s0"),
        str(v44 / "bc-bf16-sK-s2"), str(v44 / "bc-bf16-s2"), str(out / "bc-more2-s2")]  # fmt: skip
    mine = bcs[2::3]
    # From the control's weights, not from its BC: the third cycle after the second.
    assert [_flag(a, "--init") for a in mine] == [str(v44 / "bc-bf16-s0"), str(v44 / "bc-bf16-s2")]
    assert {(_flag(a, "--dataset"), _flag(a, "--steps"), _flag(a, "--lr"), _flag(a, "--keep"),
             _flag(a, "--precision")) for a in mine} == {
        (str(base / "demos"), "8000", "0.0002", "last", "bf16")}  # fmt: skip
    pair = lambda k: [("bc-bf16", k, str(v44 / f"bc-bf16-s{k}")),  # noqa: E731
                      ("bc-more2", k, str(out / f"bc-more2-s{k}"))]  # fmt: skip
    assert evals == pair(0) + pair(2)


def _losses(run, train, val):
    run.mkdir(parents=True, exist_ok=True)
    rows = [{"step": 100, "train_loss": 1.0, "val_loss": 1.0},
            {"step": 200, "train_loss": train, "val_loss": val}]  # fmt: skip
    (run / "metrics.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows))


@pytest.mark.parametrize(("wins", "adopt"), [(32, True), (31, False)])
def test_the_rule_beside_the_control_with_each_runs_last_loss(tmp_path, monkeypatch, wins, adopt):
    out, v44 = tmp_path / "out", tmp_path / "v44"
    _losses(out / "bc-more2-s1", 0.0011, 0.0036)
    _losses(v44 / "bc-bf16-s1", 0.0013, 0.0035)
    text, data = beside_v44(tmp_path, monkeypatch, probe_v46, "bc-more2", wins)
    # +2 of 40 on every row is +5 points; +1 is +2.5, short of the 3 asked for.
    assert data["third_cycle"]["adopt"] is adopt
    assert ("the third cycle is worth adopting." in text) is adopt
    assert f"| 1 | {wins / 40:.0%} | 75% |" in text
    assert data["last_loss"] == {"bc-more2-s1": {"train": 0.0011, "val": 0.0036},
                                 "bc-bf16-s1": {"train": 0.0013, "val": 0.0035}}  # fmt: skip
    assert "`bc-more2-s1` 0.0011, 0.0036; `bc-bf16-s1` 0.0013, 0.0035." in text
