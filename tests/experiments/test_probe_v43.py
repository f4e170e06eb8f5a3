"""Probe v43: the trained-on BC fine-tuned onto a 120-degree camera against probe v40's
`bc-more` on the fresh scenes. The `toolkit` calls and evaluations are recorded, not run."""

import json

import pytest

from experiments import probe_v43, study
from tests.experiments.test_probe_v5 import SCALE, _flag
from tests.experiments.test_probe_v19 import _eval
from tests.experiments.test_probe_v42 import bc_more_docs


def test_the_studys_flights_are_reflown_through_the_wide_camera_and_each_seed_trains_onto_it(
    tmp_path, monkeypatch
):  # fmt: skip
    calls, evals = [], []
    monkeypatch.setattr(study, "toolkit", lambda out, *args: calls.append((out, args)))
    monkeypatch.setattr(probe_v43, "evaluate", lambda out, arm, seed, policy, suites, s, w: (
        evals.append((arm, seed, policy, s.eval_episodes))))  # fmt: skip
    base, out = tmp_path / "study", tmp_path / "out"
    monkeypatch.setattr(probe_v43, "STUDY_OUT", base)
    probe_v43.run_probe(out, SCALE, workers=1, seeds=(0, 2))
    collects = [a for _, a in calls if a[0] == "collect"]
    mine = [a for a in collects if str(out) in _flag(a, "--out")]
    theirs = [a for a in collects if str(base) in _flag(a, "--out")]
    # The same parts as the study's demos, the same flags but the camera.
    assert len(mine) == len(theirs) == 2 * SCALE.demo_parts
    for new, old in zip(mine, theirs, strict=True):
        assert _flag(new, "--hfov-deg") == "120" and "--hfov-deg" not in old
        drop = lambda a: [x for x in a if str(out) not in x and str(base) not in x]  # noqa: E731
        assert [x for x in drop(new) if x not in ("--hfov-deg", "120")] == drop(old)
    merges = [a for _, a in calls if a[:2] == ("dataset", "merge")]
    assert merges[-1][2] == str(out / "demos-wide")
    bcs = [a for _, a in calls if a[0] == "pretrain"]
    assert [_flag(a, "--out") for a in bcs] == [
        str(base / "bc-s0"), str(out / "bc-wide-s0"), str(base / "bc-s2"),
        str(out / "bc-wide-s2")]  # fmt: skip
    demos = [str(base / "demos"), str(out / "demos-wide")]
    assert [_flag(a, "--dataset") for a in bcs] == demos * 2
    assert [_flag(a, "--init") for a in bcs[1::2]] == [str(base / "bc-s0"), str(base / "bc-s2")]
    assert {(_flag(a, "--steps"), _flag(a, "--keep")) for a in bcs[1::2]} == {("8000", "last")}
    assert evals == [("bc-wide", 0, str(out / "bc-wide-s0"), 60),
                     ("bc-wide", 2, str(out / "bc-wide-s2"), 60)]  # fmt: skip


@pytest.mark.parametrize(("wins", "adopt"), [(32, True), (31, False), (30, False)])
def test_the_rule_and_the_hard_walls_count(tmp_path, monkeypatch, wins, adopt):
    docs, out = bc_more_docs(tmp_path), tmp_path / "out"
    for seed in range(3):
        _eval(out, "bc-wide", 16, wins, seed=seed)
    monkeypatch.setattr(probe_v43, "V40_EVAL", tmp_path / "v40" / "eval")
    text = probe_v43.write_probe(out, docs, SCALE).read_text()
    data = json.loads((docs / "probe_v43.json").read_text())
    # +2 of 40 on every row is +5 points; +1 is +2.5, short of the 3 asked for.
    assert data["wide_adds"]["adopt"] is adopt
    assert ("the 120-degree camera is worth adopting." in text) is adopt
    assert f"| 1 | {wins / 40:.0%} | 75% | 75% |" in text
    # bc-more fails seen scenes 16-19 and fresh 50-59 of walls on every seed: 14 scenes.
    assert data["hard_walls"] == {"scenes": 14, "seeds": 3, "flown_by_some": wins - 30,
                                  "flown_by_all": wins - 30}  # fmt: skip
    assert ("ships" in data) is adopt  # weighed against the shipped recipe only once adopted
    if adopt:
        assert data["ships"]["ship"] is False  # seed 0 at 80% fresh misses the 90% moved-start bar
    assert "| bc-more (fresh) | " in text and "| bc-wide (fresh) | " in text
