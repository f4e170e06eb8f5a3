"""Probe v37: study v6's BC runs trained on over twice the demos, and the same steps on
the demos alone. The `toolkit` calls and evaluations are recorded, not run."""

import json

import pytest

from experiments import probe_v37, study
from tests.experiments.test_probe_v5 import SCALE, _flag
from tests.experiments.test_probe_v36 import _episodes


def test_it_trains_each_studys_bc_on_over_the_old_and_new_demos(tmp_path, monkeypatch):
    calls, evals = [], []
    for module in (study, probe_v37):
        monkeypatch.setattr(module, "toolkit", lambda out, *args: calls.append(args))
    monkeypatch.setattr(probe_v37, "evaluate", lambda out, arm, seed, policy, suites, s, w: (
        evals.append((arm, seed, policy, suites))))  # fmt: skip
    base, out = tmp_path / "study", tmp_path / "out"
    monkeypatch.setattr(probe_v37, "STUDY_OUT", base)
    probe_v37.run_probe(out, SCALE, workers=1, seeds=(0, 1))
    collects = [c for c in calls if c[0] == "collect"]
    old = [c for c in collects if _flag(c, "--out").startswith(str(base))]
    new = [c for c in collects if _flag(c, "--out").startswith(str(out))]
    # the study's seeds for its demos; new collect seeds for the new ones, none shared
    assert {_flag(c, "--seed") for c in old} == {"0"}
    assert sorted({_flag(c, "--seed") for c in new}) == ["4", "5", "6", "7"]
    assert {_flag(c, "--family") for c in new} == {"columns", "cylinders"}
    assert len(new) == 8 and all(_flag(c, "--action-noise") == str(SCALE.noise) for c in new)
    merges = [c for c in calls if c[:2] == ("dataset", "merge")]
    assert merges[-1] == ("dataset", "merge", str(out / "demos-2x"), str(base / "demos"),
                          str(out / "demos-new"))  # fmt: skip
    bcs = [c for c in calls if c[0] == "pretrain"]
    studys, more = bcs[0:4:2], [bcs[1], bcs[3], bcs[4]]
    assert [_flag(c, "--out") for c in studys] == [str(base / "bc-s0"), str(base / "bc-s1")]
    assert all("--init" not in c for c in studys)
    want = [("bc2x", 0, "demos-2x"), ("bc2x", 1, "demos-2x"), ("bc-more", 0, "demos")]
    assert len(bcs) == 5
    for c, (arm, seed, data) in zip(more, want, strict=True):
        assert _flag(c, "--init") == str(base / f"bc-s{seed}")
        assert _flag(c, "--dataset").endswith(data) and _flag(c, "--seed") == str(seed)
        assert (_flag(c, "--steps"), _flag(c, "--lr"), _flag(c, "--keep")) == ("8000", "0.0002",
                                                                               "last")  # fmt: skip
        assert _flag(c, "--out") == str(out / f"{arm}-s{seed}")
    assert _flag(bcs[-1], "--dataset") == str(base / "demos")
    assert evals == [(a, k, str(out / f"{a}-s{k}"), study.SUITES) for a, k, _ in want]


def _write(root, arm, seeds, wins, name="results.json"):
    for seed in seeds:
        for suite, eps in _episodes(wins).items():
            where = root / "eval" / f"{arm}-{seed}"
            path = where / suite / name if name == "results.json" else where / f"{suite}.json"
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_text(json.dumps({"episodes": eps}))


@pytest.mark.parametrize(("wins", "control", "adopt"), [(17, 16, True), (17, 17, False),
                                                         (16, 15, False)])  # fmt: skip
def test_the_verdict_needs_seeds_pooled_gain_and_the_control(
    tmp_path, monkeypatch, wins, control, adopt
):
    store, out, docs = tmp_path / "store", tmp_path / "out", tmp_path / "docs"
    docs.mkdir()
    _write(store, "straight", (0,), 8, name="store")
    _write(store, "bc", (0, 1, 2), 16, name="store")
    monkeypatch.setattr(probe_v37, "STUDY", store)
    _write(out, "bc2x", (0, 1, 2), wins)
    _write(out, "bc-more", (0,), control)
    text = probe_v37.write_probe(out, docs, SCALE).read_text()
    assert f"| 0 | 80% | {wins / 20:.0%} | {control / 20:.0%} |" in text
    assert f"| 1 | 80% | {wins / 20:.0%} | – |" in text
    assert "| bc-more (seed 0) | " in text and "| straight | " in text
    verdict = "is worth adopting." if adopt else "is not adopted."
    assert verdict in text
    data = json.loads((docs / "probe_v37.json").read_text())
    assert data["adopt"] is adopt and data["beats_control"] is (wins > control)
    assert data["gain"] == pytest.approx((wins - 16) / 20)
