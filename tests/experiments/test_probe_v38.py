"""Probe v38: study v6's BC runs trained on over their own demos, seed by seed. The
`toolkit` calls and evaluations are recorded, not run."""

import json

import pytest

from experiments import probe_v38, study
from tests.experiments.test_probe_v5 import SCALE, _flag
from tests.experiments.test_probe_v37 import _write


def test_it_trains_each_studys_bc_on_over_its_own_demos(tmp_path, monkeypatch):
    calls, evals = [], []
    monkeypatch.setattr(study, "toolkit", lambda out, *args: calls.append((out, args)))
    monkeypatch.setattr(
        "experiments.probe_v37.evaluate",
        lambda out, arm, seed, policy, suites, s, w: evals.append((out, arm, seed, policy)),
    )
    base, runs, out = tmp_path / "study", tmp_path / "v37", tmp_path / "out"
    monkeypatch.setattr(probe_v38, "STUDY_OUT", base)
    monkeypatch.setattr(probe_v38, "RUNS", runs)
    probe_v38.run_probe(out, SCALE, workers=1, seeds=(0, 2))
    assert not [a for _, a in calls if a[0] == "collect" and not _flag(a, "--out").startswith(
        str(base))]  # fmt: skip
    bcs = [(o, a) for o, a in calls if a[0] == "pretrain"]
    assert [_flag(a, "--out") for _, a in bcs] == [
        str(base / "bc-s0"), str(runs / "bc-more-s0"), str(base / "bc-s2"),
        str(runs / "bc-more-s2"),
    ]  # fmt: skip
    for (where, a), seed in zip(bcs[1::2], (0, 2), strict=True):
        assert where == out  # logged as this probe's compute
        assert _flag(a, "--init") == str(base / f"bc-s{seed}") and "--init" not in bcs[0][1]
        assert _flag(a, "--dataset") == str(base / "demos") and _flag(a, "--seed") == str(seed)
        assert (_flag(a, "--steps"), _flag(a, "--lr"), _flag(a, "--keep")) == ("8000", "0.0002",
                                                                               "last")  # fmt: skip
    assert evals == [(out, "bc-more", k, str(runs / f"bc-more-s{k}")) for k in (0, 2)]


@pytest.mark.parametrize(("wins", "adopt"), [(17, True), (16, False)])
def test_the_verdict_needs_two_seeds_and_the_pooled_gain(tmp_path, monkeypatch, wins, adopt):
    store, out, docs = tmp_path / "store", tmp_path / "out", tmp_path / "docs"
    docs.mkdir()
    _write(store, "straight", (0,), 8, name="store")
    _write(store, "bc", (0, 1, 2), 16, name="store")
    _write(store, "dagger", (0, 1, 2), 15, name="store")
    twice = tmp_path / "probe_v37.json"
    twice.write_text(json.dumps({"heldout_by_seed": {"bc2x": {"0": 0.9, "1": 0.7}}}))
    monkeypatch.setattr(probe_v38, "STUDY", store)
    monkeypatch.setattr(probe_v38, "TWICE", twice)
    _write(out, "bc-more", (0, 1, 2), wins)
    text = probe_v38.write_probe(out, docs, SCALE).read_text()
    assert "| seed | bc | dagger | bc-more | bc2x |" in text
    assert f"| 0 | 80% | 75% | {wins / 20:.0%} | 90% |" in text
    assert f"| 2 | 80% | 75% | {wins / 20:.0%} | – |" in text
    assert "| dagger (3 seeds) | " in text and "| straight | " in text
    verdict = "is worth adopting as BC's recipe." if adopt else "is not adopted."
    assert verdict in text
    data = json.loads((docs / "probe_v38.json").read_text())
    assert data["adopt"] is adopt and data["wins"] == (3 if adopt else 0)
    assert data["gain"] == pytest.approx((wins - 16) / 20)
