"""Probe v55: probe v51's noisier flights and the L1 loss together, seed by seed beside
probe v44's control. The `toolkit` calls and evaluations are recorded, not run."""

import json

import pytest

from experiments import probe_v28, probe_v55
from tests.experiments.test_probe_v5 import SCALE, _flag
from tests.experiments.test_probe_v19 import _eval
from tests.experiments.test_probe_v45 import beside_v44, run_beside_v44


def test_the_arm_trains_under_l1_on_both_flight_sets_from_the_controls_bc(
    tmp_path, monkeypatch
):  # fmt: skip
    v51 = tmp_path / "v51"
    monkeypatch.setattr(probe_v55, "V51_OUT", v51)
    calls, evals, base, v44, out = run_beside_v44(tmp_path, monkeypatch, probe_v55)
    collects = [a for _, a in calls if a[0] == "collect"]
    new = [a for a in collects if str(v51) in _flag(a, "--out")]  # probe v51's, reused
    assert [(_flag(a, "--family"), _flag(a, "--seed")) for a in new] == [
        ("columns", "4"), ("columns", "5"), ("cylinders", "4"), ("cylinders", "5")]  # fmt: skip
    assert {_flag(a, "--action-noise") for a in new} == {"0.3"}
    assert not [a for a in collects if str(out) in _flag(a, "--out")]  # no flights of its own
    merges = [a for _, a in calls if a[:2] == ("dataset", "merge")]
    assert merges[-1] == ("dataset", "merge", str(out / "demos-both"), str(base / "demos"),
                          str(v51 / "demos-dart3"))  # fmt: skip
    bcs = [a for _, a in calls if a[0] == "pretrain"]
    assert [_flag(a, "--out") for a in bcs] == [
        str(p) for k in (0, 2)
        for p in (v44 / f"bc-bf16-sK-s{k}", v44 / f"bc-bf16-s{k}", out / f"bc-l1-dart3-s{k}")
    ]  # fmt: skip
    for k, (control, mine) in zip((0, 2), (bcs[1:3], bcs[4:6]), strict=True):
        assert _flag(mine, "--init") == _flag(control, "--init") == str(v44 / f"bc-bf16-sK-s{k}")
        assert _flag(mine, "--loss") == "l1" and "--loss" not in control
        assert _flag(mine, "--dataset") == str(out / "demos-both")
        assert _flag(control, "--dataset") == str(base / "demos")
        assert _flag(mine, "--precision") == _flag(control, "--precision") == "bf16"
    pair = lambda k: [("bc-bf16", k, str(v44 / f"bc-bf16-s{k}")),  # noqa: E731
                      ("bc-l1-dart3", k, str(out / f"bc-l1-dart3-s{k}"))]  # fmt: skip
    assert evals == pair(0) + pair(2)


@pytest.mark.parametrize(("wins", "adopt"), [(32, True), (31, False)])
def test_the_rule_says_whether_the_two_together_are_worth_adopting(
    tmp_path, monkeypatch, wins, adopt
):  # fmt: skip
    text, data = beside_v44(tmp_path, monkeypatch, probe_v55, "bc-l1-dart3", wins)
    assert data["l1_dart3"]["adopt"] is adopt
    assert ("the two together is worth adopting" in text) is adopt
    assert f"| 2 | {wins / 40:.0%} | 75% |" in text


@pytest.mark.parametrize(("recipe", "ships"), [(36, True), (37, False)])
def test_once_adopted_the_recipe_is_checked_against_the_shipped_recipe(
    tmp_path, monkeypatch, recipe, ships
):  # fmt: skip
    v35 = tmp_path / "v35"
    for seed in range(3):
        _eval(v35, "recipe", 16, recipe, seed=seed)
    rows = probe_v28.split(v35, SCALE, "recipe")["recipe (fresh)"]
    (tmp_path / "docs").mkdir()
    (tmp_path / "docs" / "probe_v35.json").write_text(json.dumps({
        "fresh_by_seed": {str(k): recipe / 40 for k in range(3)},
        "pooled_fresh": {"round 1, 3 seeds (fresh)": rows}}))  # fmt: skip
    # 37 of 40 on every row: 92.5% fresh held-out and moved-start, over probe v27's bar.
    text, data = beside_v44(tmp_path, monkeypatch, probe_v55, "bc-l1-dart3", 37)
    assert data["l1_dart3"]["adopt"] is True
    assert data["ships"]["seed0_bar"] is True
    assert data["ships"]["ship"] is ships  # +2.5 points over the recipe's 36, 0 over 37
    end = "replaces the shipped policy" if ships else "is not shipped"
    assert f"its seed-0 run {end}." in text
    assert "The rule set before seeds 0-1 ran: `bc-l1-dart3` beats the `shipped recipe`" in text


def test_no_ship_check_before_the_pair_rule_adopts(tmp_path, monkeypatch):
    text, data = beside_v44(tmp_path, monkeypatch, probe_v55, "bc-l1-dart3", 31)
    assert data["l1_dart3"]["adopt"] is False
    assert "ships" not in data and "shipped recipe" not in text
