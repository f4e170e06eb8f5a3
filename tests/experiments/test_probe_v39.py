"""Probe v39: study v6's BC recipe with no early stop. The `toolkit` calls and evaluations
are recorded, not run."""

import json

import pytest

from experiments import probe_v39, study
from tests.experiments.test_probe_v5 import SCALE, _flag
from tests.experiments.test_probe_v37 import _write


def test_it_trains_bc_from_scratch_through_its_whole_schedule(tmp_path, monkeypatch):
    calls, evals = [], []
    monkeypatch.setattr(study, "toolkit", lambda out, *args: calls.append(args))
    monkeypatch.setattr(probe_v39, "evaluate", lambda out, arm, seed, policy, suites, s, w: (
        evals.append((out, arm, seed, policy, suites))))  # fmt: skip
    base, out = tmp_path / "study", tmp_path / "out"
    monkeypatch.setattr(probe_v39, "STUDY_OUT", base)
    probe_v39.run_probe(out, SCALE, workers=1, seeds=(1,))
    assert {_flag(c, "--out").split("/")[-2] for c in calls if c[0] == "collect"} == {"study"}
    (bc,) = [c for c in calls if c[0] == "pretrain"]
    assert "--init" not in bc and _flag(bc, "--keep") == "last"
    assert _flag(bc, "--dataset") == str(base / "demos") and _flag(bc, "--seed") == "1"
    assert (_flag(bc, "--steps"), _flag(bc, "--lr")) == (str(SCALE.bc_steps), str(SCALE.bc_lr))
    assert evals == [(out, "bc-full", 1, str(out / "bc-full-s1"), study.SUITES)]


@pytest.mark.parametrize(("seeds", "wins", "verdict"), [
    ((0, 1, 2), 17, "is worth adopting as BC's recipe."),
    ((0, 1, 2), 16, "is not adopted."),
    ((0,), 18, "is not decided yet: not all seeds have run."),
])  # fmt: skip
def test_one_seed_decides_nothing(tmp_path, monkeypatch, seeds, wins, verdict):
    store, out, docs = tmp_path / "store", tmp_path / "out", tmp_path / "docs"
    docs.mkdir()
    _write(store, "straight", (0,), 8, name="store")
    _write(store, "bc", (0, 1, 2), 16, name="store")
    more = tmp_path / "probe_v38.json"
    more.write_text(json.dumps({"heldout_by_seed": {"bc-more": {"0": 0.85}}}))
    monkeypatch.setattr(probe_v39, "STUDY", store)
    monkeypatch.setattr(probe_v39, "MORE", more)
    _write(out, "bc-full", seeds, wins)
    text = probe_v39.write_probe(out, docs, SCALE).read_text()
    assert "| seed | bc | bc-full | bc-more |" in text
    assert f"| 0 | 80% | {wins / 20:.0%} | 85% |" in text
    assert verdict in text
    data = json.loads((docs / "probe_v39.json").read_text())
    assert data["adopt"] is (verdict == "is worth adopting as BC's recipe.")
    assert data["wins"] == (len(seeds) if wins > 16 else 0)
