"""Probe v45: training flights with high starts and goals beside probe v44's control, seed by
seed. The `toolkit` calls and evaluations are recorded, not run."""

import json
import shutil

import pytest

from experiments import failures, probe_v44, probe_v45, probe_v46, study
from tests.experiments.test_probe_v5 import SCALE, _flag
from tests.experiments.test_probe_v19 import _eval, v19_docs


def test_high_flights_join_the_studys_and_each_seed_trains_beside_its_control(
    tmp_path, monkeypatch
):  # fmt: skip
    calls, evals, base, v44, out = run_beside_v44(tmp_path, monkeypatch, probe_v45)
    new = [a for _, a in calls if a[0] == "collect" and str(out) in _flag(a, "--out")]
    assert [(_flag(a, "--family"), _flag(a, "--seed")) for a in new] == [
        ("columns", "4"), ("columns", "5"), ("cylinders", "4"), ("cylinders", "5")]  # fmt: skip
    assert {(a[a.index("--endpoint-height") + 1], a[a.index("--endpoint-height") + 2])
            for a in new} == {("1", "4")}  # fmt: skip
    merges = [a for _, a in calls if a[:2] == ("dataset", "merge")]
    assert merges[-1] == ("dataset", "merge", str(out / "demos-both"), str(base / "demos"),
                          str(out / "demos-high"))  # fmt: skip
    bcs = [a for _, a in calls if a[0] == "pretrain"]
    assert [_flag(a, "--out") for a in bcs] == [
        str(v44 / "bc-bf16-sK-s0"), str(v44 / "bc-bf16-s0"), str(out / "bc-high-s0"),
        str(v44 / "bc-bf16-sK-s2"), str(v44 / "bc-bf16-s2"), str(out / "bc-high-s2")]  # fmt: skip
    mine = bcs[2::3]
    assert [_flag(a, "--init") for a in mine] == [str(v44 / "bc-bf16-sK-s0"),
                                                  str(v44 / "bc-bf16-sK-s2")]  # fmt: skip
    assert {(_flag(a, "--dataset"), _flag(a, "--steps"), _flag(a, "--keep"),
             _flag(a, "--precision")) for a in mine} == {
        (str(out / "demos-both"), "8000", "last", "bf16")}  # fmt: skip
    pair = lambda k: [("bc-bf16", k, str(v44 / f"bc-bf16-s{k}")),  # noqa: E731
                      ("bc-high", k, str(out / f"bc-high-s{k}"))]  # fmt: skip
    assert evals == pair(0) + pair(2)


@pytest.mark.parametrize(("wins", "adopt"), [(32, True), (31, False)])
def test_the_rule_on_the_seeds_both_arms_flew_and_the_ceiling_exits(
    tmp_path, monkeypatch, wins, adopt
):  # fmt: skip
    docs, out, v44 = v19_docs(tmp_path), tmp_path / "out", tmp_path / "v44"
    for seed in range(3):
        _eval(out, "bc-high", 16, wins, seed=seed)
        _eval(v44, "bc-bf16", 16, 30, seed=seed)
    _eval(v44, "bc-bf16", 0, 0, seed=3)  # a seed only the control flew: left out of the pool
    walls = {"heldout/walls": {"episodes": 60, "failed": 20, "ceiling": 7}}
    monkeypatch.setattr(failures, "sorted_failures", lambda o, arm, k: walls)
    text = probe_v45.write_probe(out, docs, SCALE, v44).read_text()
    data = json.loads((docs / "probe_v45.json").read_text())
    # +2 of 40 on every row is +5 points; +1 is +2.5, short of the 3 asked for.
    assert data["high_adds"]["adopt"] is adopt
    assert ("adding the high flights is worth adopting." in text) is adopt
    assert f"| 1 | {wins / 40:.0%} | 75% |" in text
    assert data["walls_ceiling_exits"]["bc-high"] == {"episodes": 180, "failed": 60, "ceiling": 21}
    assert "`bc-high` 60 of 180, 21" in text
    assert data["arms"]["bc-bf16 (fresh)"]["rows"]["heldout/walls"]["episodes"] == 120  # 3 seeds
    assert "| bc-bf16 (fresh) | " in text and "bc-bf16-s0 (fresh)" not in text


def test_a_part_run_is_not_decided(tmp_path, monkeypatch):
    docs, out, v44 = v19_docs(tmp_path), tmp_path / "out", tmp_path / "v44"
    _eval(out, "bc-high", 16, 32, seed=0)
    for seed in (0, 1):
        _eval(v44, "bc-bf16", 16, 30, seed=seed)
    walls = {"heldout/walls": {"episodes": 60, "failed": 20, "ceiling": 7}}
    monkeypatch.setattr(failures, "sorted_failures", lambda o, arm, k: walls)
    text = probe_v45.write_probe(out, docs, SCALE, v44).read_text()
    assert "is not decided yet: not all seeds have run." in text
    assert "| 1 | – | 75% |" in text  # seed 1's control is shown, not pooled
    assert "on seed 0 (all 60" in text


def test_a_probe_resumed_on_a_fresh_machine_keeps_its_recorded_seeds(tmp_path, monkeypatch):
    docs, out, v44 = v19_docs(tmp_path), tmp_path / "out", tmp_path / "v44"
    for seed in (0, 1):
        _eval(out, "bc-high", 16, 32, seed=seed)
        _eval(v44, "bc-bf16", 16, 30, seed=seed)
    walls = {"heldout/walls": {"episodes": 60, "failed": 20, "ceiling": 7}}
    monkeypatch.setattr(failures, "sorted_failures", lambda o, arm, k: walls)
    (out / "compute.jsonl").write_text(json.dumps({"command": "eval", "seconds": 600}) + "\n")
    probe_v45.write_probe(out, docs, SCALE, v44)
    first = json.loads((docs / "probe_v45.json").read_text())
    assert first["minutes"] == {"eval": 10.0}
    # out/ goes with the machine; the next one flies seed 2 only, the arm losing on it.
    shutil.rmtree(out), shutil.rmtree(v44)
    _eval(out, "bc-high", 16, 20, seed=2)
    _eval(v44, "bc-bf16", 16, 30, seed=2)
    for _ in range(2):  # writing again counts no seed twice
        text = probe_v45.write_probe(out, docs, SCALE, v44).read_text()
        data = json.loads((docs / "probe_v45.json").read_text())
        assert data["fresh_by_seed"]["bc-high"] == {"0": 0.8, "1": 0.8, "2": 0.5}
        assert data["high_adds"]["wins"] == 2 and data["high_adds"]["adopt"] is False
        walls_row = data["arms"]["bc-high (fresh)"]["rows"]["heldout/walls"]
        assert (walls_row["episodes"], walls_row["success_rate"]) == (120, 84 / 120)
        assert data["arms"]["bc-high-s0 (seen)"] == first["arms"]["bc-high-s0 (seen)"]
        assert data["walls_ceiling_exits"]["bc-high"]["episodes"] == 60  # seed 2's, from out/
        assert "Seeds 0, 1 are the probe's earlier records" in text
        assert data["minutes_earlier"] == first["minutes"] and "eval 10" in text
    # With no flights here at all, the records alone still decide.
    shutil.rmtree(out), shutil.rmtree(v44)
    probe_v45.write_probe(out, docs, SCALE, v44)
    again = json.loads((docs / "probe_v45.json").read_text())
    assert again["high_adds"] == data["high_adds"]
    assert again["fresh_by_seed"] == data["fresh_by_seed"]


def beside_v44(tmp_path, monkeypatch, probe, arm, wins):
    """`probe.write_probe` on `arm` (fresh wins of 40 per row, seeds 0-2) beside probe v44's
    `bc-bf16` (30 of 40), 20 of 60 walls failures with 7 through the ceiling: (text, json)."""
    docs, out, v44 = v19_docs(tmp_path), tmp_path / "out", tmp_path / "v44"
    for seed in range(3):
        _eval(out, arm, 16, wins, seed=seed)
        _eval(v44, "bc-bf16", 16, 30, seed=seed)
    walls = {"heldout/walls": {"episodes": 60, "failed": 20, "ceiling": 7}}
    monkeypatch.setattr(failures, "sorted_failures", lambda o, a, k: walls)
    name = probe.__name__.split(".")[-1]
    text = probe.write_probe(out, docs, SCALE, v44).read_text()
    return text, json.loads((docs / f"{name}.json").read_text())


def run_beside_v44(tmp_path, monkeypatch, probe):
    """`probe.run_probe` on seeds 0 and 2 with its `toolkit` calls and evaluations recorded,
    not run: (calls, evals, study out, probe v44's out, the probe's out)."""
    calls, evals = [], []
    for module in (study, probe_v45):
        monkeypatch.setattr(module, "toolkit", lambda out, *args: calls.append((out, args)))
    record = lambda out, arm, seed, policy, suites, s, w: evals.append((arm, seed, policy))  # noqa: E731
    for module in (probe_v44, probe_v45, probe_v46):
        monkeypatch.setattr(module, "evaluate", record)
    base, v44, out = tmp_path / "study", tmp_path / "v44", tmp_path / "out"
    monkeypatch.setattr(probe_v44, "STUDY_OUT", base)
    for module in {probe, probe_v45}:
        monkeypatch.setattr(module, "V44_OUT", v44)
    probe.run_probe(out, SCALE, workers=1, seeds=(0, 2))
    return calls, evals, base, v44, out
