"""Probe v42: the trained-on BC with groves flights against probe v40's `bc-more` on the
fresh scenes. The `toolkit` calls and evaluations are recorded, not run."""

import json

import pytest

from experiments import probe_v19, probe_v28, probe_v42, study
from experiments.results import ROW_ORDER
from tests.experiments.test_probe_v5 import SCALE, _flag
from tests.experiments.test_probe_v19 import _eval, v19_docs


def bc_more_docs(tmp_path):
    """`v19_docs` with probe v40's `bc-more` and probe v35's shipped recipe beside it, both
    flying 16 of the 20 seen and 30 of the 40 fresh scenes of every row on seeds 0-2 (their
    evaluations under tmp_path/v40 and tmp_path/v35)."""
    docs, v40 = v19_docs(tmp_path), tmp_path / "v40"
    for seed in range(3):
        _eval(v40, "bc-more", 16, 30, seed=seed)
        _eval(tmp_path / "v35", "recipe", 16, 30, seed=seed)
    parts = probe_v28.split(v40, SCALE, "bc-more")
    by_seed = {"bc-more": {str(k): 0.75 for k in range(3)}}
    (docs / "probe_v40.json").write_text(json.dumps({"arms": parts, "fresh_by_seed": by_seed}))
    recipe = probe_v19.split(tmp_path / "v35", SCALE, ("recipe",))["recipe (fresh)"]
    (docs / "probe_v35.json").write_text(json.dumps({
        "fresh_by_seed": {str(k): 0.75 for k in range(3)},
        "pooled_fresh": {"round 1, 3 seeds (fresh)": recipe}}))  # fmt: skip
    return docs


def test_groves_flights_join_the_studys_demos_before_each_seed_trains_on(
    tmp_path, monkeypatch
):  # fmt: skip
    calls, evals = [], []
    monkeypatch.setattr(study, "toolkit", lambda out, *args: calls.append((out, args)))
    monkeypatch.setattr(probe_v42, "toolkit", lambda out, *args: calls.append((out, args)))
    monkeypatch.setattr(probe_v42, "evaluate", lambda out, arm, seed, policy, suites, s, w: (
        evals.append((arm, seed, policy, s.eval_episodes))))  # fmt: skip
    base, out = tmp_path / "study", tmp_path / "out"
    monkeypatch.setattr(probe_v42, "STUDY_OUT", base)
    probe_v42.run_probe(out, SCALE, workers=1, seeds=(0, 2))
    new = [a for _, a in calls if a[0] == "collect" and str(out) in _flag(a, "--out")]
    assert [(_flag(a, "--family"), _flag(a, "--seed")) for a in new] == [
        ("groves", str(k)) for k in range(4)]  # fmt: skip
    merges = [a for _, a in calls if a[:2] == ("dataset", "merge")]
    assert merges[-1] == ("dataset", "merge", str(out / "demos-wide"), str(base / "demos"),
                          str(out / "demos-new"))  # fmt: skip
    bcs = [a for _, a in calls if a[0] == "pretrain"]
    assert [_flag(a, "--out") for a in bcs] == [
        str(base / "bc-s0"), str(out / "bc-groves-s0"), str(base / "bc-s2"),
        str(out / "bc-groves-s2")]  # fmt: skip
    assert [_flag(a, "--dataset") for a in bcs] == [
        str(base / "demos"),
        str(out / "demos-wide"),
    ] * 2
    assert [_flag(a, "--init") for a in bcs[1::2]] == [str(base / "bc-s0"), str(base / "bc-s2")]
    assert {(_flag(a, "--steps"), _flag(a, "--keep")) for a in bcs[1::2]} == {("8000", "last")}
    assert evals == [("bc-groves", 0, str(out / "bc-groves-s0"), 60),
                     ("bc-groves", 2, str(out / "bc-groves-s2"), 60)]  # fmt: skip


@pytest.mark.parametrize(
    ("walls", "others", "adopt"),
    [(32, 32, True),  # +2 of 40 on every row: +5 points, nothing lost elsewhere
     (30, 30, False),  # the same as `bc-more`
     (40, 29, False)],  # +10 on walls, -1 elsewhere: +3 held-out, but 2.5 lost without walls
)  # fmt: skip
def test_the_rule_needs_the_gain_and_nothing_lost_without_walls(tmp_path, walls, others, adopt):
    docs, out = bc_more_docs(tmp_path), tmp_path / "out"
    for seed in range(3):
        rows = {r: walls if r == "heldout/walls" else others for r in ROW_ORDER}
        _eval(out, "bc-groves", 16, rows, seed=seed)
    text = probe_v42.write_probe(out, docs, SCALE).read_text()
    data = json.loads((docs / "probe_v42.json").read_text())
    assert data["groves_adds"]["adopt"] is adopt
    assert ("the groves flights are worth adopting." in text) is adopt
    assert data["groves_adds"]["drop_without_walls"] == pytest.approx((30 - others) / 40)
    held = (walls + 4 * others) / 5 / 40
    assert f"| 1 | {held:.0%} ({others / 40:.0%}) | 75% (75%) | 75% |" in text
    assert ("ships" in data) is adopt  # weighed against the shipped recipe only once adopted
    if adopt:
        assert data["ships"]["ship"] is False  # seed 0 at 80% fresh misses the 90% moved-start bar
    assert "| bc-more (fresh) | " in text and "| bc-groves (fresh) | " in text
    assert "flights not found" in text  # no groves flights were collected here
