"""Probe v51: 400 flights under DART noise 0.3 join the study's, seed by seed beside probe
v44's control. The `toolkit` calls and evaluations are recorded, not run."""

import pytest

from experiments import probe_v51
from tests.experiments.test_probe_v5 import _flag
from tests.experiments.test_probe_v45 import beside_v44, run_beside_v44


def test_noisier_flights_join_the_studys_and_each_seed_trains_beside_its_control(
    tmp_path, monkeypatch
):  # fmt: skip
    calls, evals, base, v44, out = run_beside_v44(tmp_path, monkeypatch, probe_v51)
    collects = [a for _, a in calls if a[0] == "collect"]
    new = [a for a in collects if str(out) in _flag(a, "--out")]
    assert [(_flag(a, "--family"), _flag(a, "--seed")) for a in new] == [
        ("columns", "4"), ("columns", "5"), ("cylinders", "4"), ("cylinders", "5")]  # fmt: skip
    # The one change to the flights: the noise; the study's own keep theirs.
    assert {_flag(a, "--action-noise") for a in new} == {"0.3"}
    assert {_flag(a, "--action-noise") for a in collects if a not in new} == {"0.15"}
    strip = lambda a: [x for i, x in enumerate(a) if i not in (a.index("--out") + 1,  # noqa: E731
                       a.index("--action-noise") + 1, a.index("--seed") + 1)]  # fmt: skip
    assert {tuple(strip(a)) for a in new} <= {tuple(strip(a)) for a in collects if a not in new}
    merges = [a for _, a in calls if a[:2] == ("dataset", "merge")]
    assert merges[-1] == ("dataset", "merge", str(out / "demos-both"), str(base / "demos"),
                          str(out / "demos-dart3"))  # fmt: skip
    bcs = [a for _, a in calls if a[0] == "pretrain"]
    assert [_flag(a, "--out") for a in bcs] == [
        str(v44 / "bc-bf16-sK-s0"), str(v44 / "bc-bf16-s0"), str(out / "bc-dart3-s0"),
        str(v44 / "bc-bf16-sK-s2"), str(v44 / "bc-bf16-s2"), str(out / "bc-dart3-s2")]  # fmt: skip
    for control, mine in (bcs[1:3], bcs[4:6]):
        assert _flag(mine, "--init") == _flag(control, "--init")
        assert _flag(mine, "--dataset") == str(out / "demos-both")
        assert _flag(control, "--dataset") == str(base / "demos")
    pair = lambda k: [("bc-bf16", k, str(v44 / f"bc-bf16-s{k}")),  # noqa: E731
                      ("bc-dart3", k, str(out / f"bc-dart3-s{k}"))]  # fmt: skip
    assert evals == pair(0) + pair(2)


@pytest.mark.parametrize(("wins", "adopt"), [(32, True), (31, False)])
def test_the_rule_says_whether_the_noisier_flights_are_worth_adopting(
    tmp_path, monkeypatch, wins, adopt
):  # fmt: skip
    text, data = beside_v44(tmp_path, monkeypatch, probe_v51, "bc-dart3", wins)
    assert data["dart3"]["adopt"] is adopt
    assert ("adding the noisier flights is worth adopting" in text) is adopt
    assert f"| 2 | {wins / 40:.0%} | 75% |" in text
    assert data["noise"] == 0.3
