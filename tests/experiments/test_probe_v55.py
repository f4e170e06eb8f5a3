"""Probe v55: probe v51's noisier flights and the L1 loss together, seed by seed beside
probe v44's control. The `toolkit` calls and evaluations are recorded, not run."""

import pytest

from experiments import probe_v55
from tests.experiments.test_probe_v5 import _flag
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
