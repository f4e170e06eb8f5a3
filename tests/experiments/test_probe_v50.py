"""Probe v50: the control's own BC trained on under --loss l1, seed by seed beside probe
v44's run. The `toolkit` calls and evaluations are recorded, not run."""

import pytest

from experiments import probe_v50
from tests.experiments.test_probe_v5 import _flag
from tests.experiments.test_probe_v45 import beside_v44, run_beside_v44


def test_the_arm_trains_on_from_the_controls_bc_under_l1(tmp_path, monkeypatch):
    calls, evals, base, v44, out = run_beside_v44(tmp_path, monkeypatch, probe_v50)
    bcs = [a for _, a in calls if a[0] == "pretrain"]
    assert [_flag(a, "--out") for a in bcs] == [
        str(v44 / "bc-bf16-sK-s0"), str(v44 / "bc-bf16-s0"), str(out / "bc-l1-s0"),
        str(v44 / "bc-bf16-sK-s2"), str(v44 / "bc-bf16-s2"), str(out / "bc-l1-s2")]  # fmt: skip
    assert {_flag(a, "--dataset") for a in bcs} == {str(base / "demos")}
    # The one change: --loss l1 on the same steps from the same weights.
    for k, (control, mine) in zip((0, 2), (bcs[1:3], bcs[4:6]), strict=True):
        assert _flag(mine, "--init") == _flag(control, "--init") == str(v44 / f"bc-bf16-sK-s{k}")
        assert _flag(mine, "--loss") == "l1" and "--loss" not in control
        i = mine.index("--loss")
        assert [*mine[:i], *mine[i + 2 :]] == [
            str(out / f"bc-l1-s{k}") if x == str(v44 / f"bc-bf16-s{k}") else x
            for x in control]  # fmt: skip
    pair = lambda k: [("bc-bf16", k, str(v44 / f"bc-bf16-s{k}")),  # noqa: E731
                      ("bc-l1", k, str(out / f"bc-l1-s{k}"))]  # fmt: skip
    assert evals == pair(0) + pair(2)


@pytest.mark.parametrize(("wins", "adopt"), [(32, True), (31, False)])
def test_the_rule_says_whether_the_l1_loss_is_worth_adopting(tmp_path, monkeypatch, wins, adopt):
    text, data = beside_v44(tmp_path, monkeypatch, probe_v50, "bc-l1", wins)
    assert data["l1"]["adopt"] is adopt
    assert ("the L1 loss is worth adopting" in text) is adopt
    assert f"| 2 | {wins / 40:.0%} | 75% |" in text
