"""Probe v47: today's BC recipe on depth frames, seed by seed beside probe v44's gray run. The
`toolkit` calls and evaluations are recorded, not run."""

import pytest

from experiments import probe_v47
from tests.experiments.test_probe_v5 import _flag
from tests.experiments.test_probe_v45 import beside_v44, run_beside_v44


def test_the_studys_flights_are_flown_again_in_depth_and_each_seed_trains_beside_gray(
    tmp_path, monkeypatch
):  # fmt: skip
    calls, evals, base, v44, out = run_beside_v44(tmp_path, monkeypatch, probe_v47)
    collects = [a for _, a in calls if a[0] == "collect"]
    gray = [a for a in collects if str(base) in _flag(a, "--out")]
    depth = [a for a in collects if str(out) in _flag(a, "--out")]
    # The same scenes and flights, the frames the only change.
    strip = lambda a: [x for x in a if x not in ("gray", "depth") and str(out) not in x  # noqa: E731
                       and str(base) not in x]  # fmt: skip
    assert [strip(a) for a in depth] == [strip(a) for a in gray] and depth
    assert {_flag(a, "--image") for a in depth} == {"depth"}
    assert {_flag(a, "--image") for a in gray} == {"gray"}
    bcs = [a for _, a in calls if a[0] == "pretrain"]
    assert [_flag(a, "--out") for a in bcs] == [
        str(v44 / "bc-bf16-sK-s0"), str(v44 / "bc-bf16-s0"),
        str(out / "bc-depth-sK-s0"), str(out / "bc-depth-s0"),
        str(v44 / "bc-bf16-sK-s2"), str(v44 / "bc-bf16-s2"),
        str(out / "bc-depth-sK-s2"), str(out / "bc-depth-s2")]  # fmt: skip
    mine = [a for a in bcs if str(out) in _flag(a, "--out")]
    assert {_flag(a, "--dataset") for a in mine} == {str(out / "demos-depth")}
    assert [(_flag(a, "--init"), _flag(a, "--steps"), _flag(a, "--keep")) for a in mine[1::2]] == [
        (str(out / f"bc-depth-sK-s{k}"), "8000", "last") for k in (0, 2)]  # fmt: skip
    assert {_flag(a, "--precision") for a in mine} == {"bf16"}
    pair = lambda k: [("bc-bf16", k, str(v44 / f"bc-bf16-s{k}")),  # noqa: E731
                      ("bc-depth", k, str(out / f"bc-depth-s{k}"))]  # fmt: skip
    assert evals == pair(0) + pair(2)


@pytest.mark.parametrize(("wins", "closes"), [(32, True), (31, False)])
def test_the_rule_says_whether_depth_closes_more_of_the_gap(tmp_path, monkeypatch, wins, closes):
    text, data = beside_v44(tmp_path, monkeypatch, probe_v47, "bc-depth", wins)
    assert data["depth_closes"]["adopt"] is closes
    assert ("depth closes more of the gap than gray." in text) is closes
    assert ("depth does not close more of the gap than gray." in text) is not closes
    assert f"| 2 | {wins / 40:.0%} | 75% |" in text
