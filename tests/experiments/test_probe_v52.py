"""Probe v52: today's BC recipe under --loss l1 in both cycles, seed by seed beside probe
v44's run. The `toolkit` calls and evaluations are recorded, not run."""

import pytest

from experiments import probe_v52
from tests.experiments.test_probe_v5 import _flag
from tests.experiments.test_probe_v45 import beside_v44, run_beside_v44


def test_both_cycles_train_under_l1_beside_the_control(tmp_path, monkeypatch):
    calls, evals, base, v44, out = run_beside_v44(tmp_path, monkeypatch, probe_v52)
    bcs = [a for _, a in calls if a[0] == "pretrain"]
    assert [_flag(a, "--out") for a in bcs] == [
        str(v44 / "bc-bf16-sK-s0"), str(v44 / "bc-bf16-s0"),
        str(out / "bc-l1-both-sK-s0"), str(out / "bc-l1-both-s0"),
        str(v44 / "bc-bf16-sK-s2"), str(v44 / "bc-bf16-s2"),
        str(out / "bc-l1-both-sK-s2"), str(out / "bc-l1-both-s2")]  # fmt: skip
    assert {_flag(a, "--dataset") for a in bcs} == {str(base / "demos")}
    losses = [a.count("--loss") and _flag(a, "--loss") for a in bcs]
    assert losses == [0, 0, "l1", "l1", 0, 0, "l1", "l1"]
    # Otherwise the same calls as the control's, from the arm's own BC.
    for control, mine in ((bcs[0:2], bcs[2:4]), (bcs[4:6], bcs[6:8])):
        for c, m in zip(control, mine, strict=True):
            i = m.index("--loss")
            rename = lambda x: x.replace(str(v44 / "bc-bf16"), str(out / "bc-l1-both"))  # noqa: E731
            assert [*m[:i], *m[i + 2 :]] == [rename(x) for x in c]
    pair = lambda k: [("bc-bf16", k, str(v44 / f"bc-bf16-s{k}")),  # noqa: E731
                      ("bc-l1-both", k, str(out / f"bc-l1-both-s{k}"))]  # fmt: skip
    assert evals == pair(0) + pair(2)


@pytest.mark.parametrize(("wins", "adopt"), [(32, True), (31, False)])
def test_the_rule_says_whether_l1_in_both_cycles_is_worth_adopting(
    tmp_path, monkeypatch, wins, adopt
):  # fmt: skip
    text, data = beside_v44(tmp_path, monkeypatch, probe_v52, "bc-l1-both", wins)
    assert data["l1_both"]["adopt"] is adopt
    assert ("L1 in both cycles is worth adopting" in text) is adopt
    assert f"| 2 | {wins / 40:.0%} | 75% |" in text
