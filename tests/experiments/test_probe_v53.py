"""Probe v53: probe v40's `bc-more` recipe on flights re-flown with the turning camera,
against `bc-more` on the fresh scenes. The `toolkit` calls and evaluations are recorded,
not run."""

import json

import pytest

from experiments import probe_v53, study
from tests.experiments.test_probe_v5 import SCALE, _flag
from tests.experiments.test_probe_v19 import _eval
from tests.experiments.test_probe_v42 import bc_more_docs


def test_the_studys_flights_are_reflown_with_the_turning_camera_and_both_cycles_train_on_them(
    tmp_path, monkeypatch
):  # fmt: skip
    calls, evals = [], []
    monkeypatch.setattr(study, "toolkit", lambda out, *args: calls.append((out, args)))
    monkeypatch.setattr(probe_v53, "evaluate", lambda out, arm, seed, policy, suites, s, w: (
        evals.append((arm, seed, policy, s.eval_episodes))))  # fmt: skip
    out = tmp_path / "out"
    probe_v53.run_probe(out, SCALE, workers=1, seeds=(0, 2))
    collects = [a for _, a in calls if a[0] == "collect"]
    # The study's demo parts and flags, with the camera turning.
    study_calls = []
    monkeypatch.setattr(study, "toolkit", lambda out, *args: study_calls.append(args))
    study.collect_demos(tmp_path / "s", "demos", study.demo_parts(SCALE), SCALE, ["-w"])
    theirs = [a for a in study_calls if a[0] == "collect"]
    assert len(collects) == len(theirs) == 2 * SCALE.demo_parts
    for new, old in zip(collects, theirs, strict=True):
        assert _flag(new, "--yaw") == "velocity" and "--yaw" not in old
        keep = lambda a: [x for x in a if "/" not in x and x not in ("-w", "1", "--workers")]  # noqa: E731
        assert [x for x in keep(new) if x not in ("--yaw", "velocity")] == keep(old)
    merges = [a for _, a in calls if a[:2] == ("dataset", "merge")]
    assert merges[-1][2] == str(out / "demos-yaw")
    bcs = [a for _, a in calls if a[0] == "pretrain"]
    assert [_flag(a, "--out") for a in bcs] == [
        str(out / "bc-yaw-bc-s0"), str(out / "bc-yaw-s0"), str(out / "bc-yaw-bc-s2"),
        str(out / "bc-yaw-s2")]  # fmt: skip
    assert {_flag(a, "--dataset") for a in bcs} == {str(out / "demos-yaw")}
    assert {_flag(a, "--precision") for a in bcs} == {"fp32"}
    assert [_flag(a, "--init") for a in bcs[1::2]] == [str(bcs[0][bcs[0].index("--out") + 1]),
                                                       str(out / "bc-yaw-bc-s2")]  # fmt: skip
    assert "--init" not in bcs[0] and _flag(bcs[0], "--steps") == str(SCALE.bc_steps)
    assert {(_flag(a, "--steps"), _flag(a, "--keep")) for a in bcs[1::2]} == {("8000", "last")}
    assert evals == [("bc-yaw", 0, str(out / "bc-yaw-s0"), 60),
                     ("bc-yaw", 2, str(out / "bc-yaw-s2"), 60)]  # fmt: skip


@pytest.mark.parametrize(("wins", "adopt"), [(32, True), (31, False)])
def test_the_rule_and_the_hard_walls_count(tmp_path, monkeypatch, wins, adopt):
    docs, out = bc_more_docs(tmp_path), tmp_path / "out"
    # bc-more fails seen scenes 16-19 and fresh 50-59 of walls on every seed: 14 scenes.
    hard = [*range(16, 20), *range(50, 60)]
    (docs / "walls_view.json").write_text(json.dumps({"failed": hard}))
    for seed in range(3):
        _eval(out, "bc-yaw", 16, wins, seed=seed)
    text = probe_v53.write_probe(out, docs, SCALE).read_text()
    data = json.loads((docs / "probe_v53.json").read_text())
    # +2 of 40 on every row is +5 points; +1 is +2.5, short of the 3 asked for.
    assert data["yaw_adds"]["adopt"] is adopt
    assert ("the turning camera is worth adopting." in text) is adopt
    assert f"| 1 | {wins / 40:.0%} | 75% | 75% |" in text
    assert data["hard_walls"] == {"scenes": 14, "seeds": 3, "flown_by_some": wins - 30,
                                  "flown_by_all": wins - 30}  # fmt: skip
    assert ("ships" in data) is adopt
    assert "| bc-more (fresh) | " in text and "| bc-yaw (fresh) | " in text


def test_one_seed_reports_without_deciding(tmp_path):
    docs, out = bc_more_docs(tmp_path), tmp_path / "out"
    (docs / "walls_view.json").write_text(json.dumps({"failed": [50, 51]}))
    _eval(out, "bc-yaw", 16, 32, seed=0)
    text = probe_v53.write_probe(out, docs, SCALE).read_text()
    data = json.loads((docs / "probe_v53.json").read_text())
    assert "| 1 | – | 75% | 75% |" in text and data["hard_walls"]["seeds"] == 1
    assert data["yaw_adds"]["adopt"] is False
