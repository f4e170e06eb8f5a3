"""Probe v48: today's BC recipe with a wider frame CNN, seed by seed beside probe v44's run.
The `toolkit` calls and evaluations are recorded, not run."""

import pytest

from experiments import probe_v48
from tests.experiments.test_probe_v5 import _flag
from tests.experiments.test_probe_v45 import beside_v44, run_beside_v44


def test_only_the_from_scratch_bc_is_wider_and_each_seed_trains_beside_its_control(
    tmp_path, monkeypatch
):  # fmt: skip
    calls, evals, base, v44, out = run_beside_v44(tmp_path, monkeypatch, probe_v48)
    # One set of demos, the study's, for both arms.
    collects = {_flag(a, "--out") for _, a in calls if a[0] == "collect"}
    assert collects and all(c.startswith(str(base)) for c in collects)
    bcs = [a for _, a in calls if a[0] == "pretrain"]
    assert [_flag(a, "--out") for a in bcs] == [
        str(v44 / "bc-bf16-sK-s0"), str(v44 / "bc-bf16-s0"),
        str(out / "bc-wide-cnn-sK-s0"), str(out / "bc-wide-cnn-s0"),
        str(v44 / "bc-bf16-sK-s2"), str(v44 / "bc-bf16-s2"),
        str(out / "bc-wide-cnn-sK-s2"), str(out / "bc-wide-cnn-s2")]  # fmt: skip
    assert {_flag(a, "--dataset") for a in bcs} == {str(base / "demos")}
    widths = [a.count("--channels") and _flag(a, "--channels") for a in bcs]
    # The continued runs take their network from --init.
    assert widths == [0, 0, "16,32,64,128", 0, 0, 0, "16,32,64,128", 0]
    mine = [a for a in bcs if str(out) in _flag(a, "--out")]
    assert [(_flag(a, "--init"), _flag(a, "--steps"), _flag(a, "--keep")) for a in mine[1::2]] == [
        (str(out / f"bc-wide-cnn-sK-s{k}"), "8000", "last") for k in (0, 2)]  # fmt: skip
    assert {_flag(a, "--precision") for a in bcs} == {"bf16"}
    pair = lambda k: [("bc-bf16", k, str(v44 / f"bc-bf16-s{k}")),  # noqa: E731
                      ("bc-wide-cnn", k, str(out / f"bc-wide-cnn-s{k}"))]  # fmt: skip
    assert evals == pair(0) + pair(2)


@pytest.mark.parametrize(("wins", "adopt"), [(32, True), (31, False)])
def test_the_rule_says_whether_the_wider_encoder_is_worth_adopting(
    tmp_path, monkeypatch, wins, adopt
):  # fmt: skip
    text, data = beside_v44(tmp_path, monkeypatch, probe_v48, "bc-wide-cnn", wins)
    assert data["wide_cnn"]["adopt"] is adopt and data["channels"] == [16, 32, 64, 128]
    assert ("the wider encoder is worth adopting" in text) is adopt
    assert f"| 2 | {wins / 40:.0%} | 75% |" in text
    assert "conv widths 16-32-64-128 (`--channels`)" in text
