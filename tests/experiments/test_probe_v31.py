"""Probe v31: the shipped recipe, unchanged, on seed 2. The `toolkit` calls and evaluations
are recorded, not run."""

import json

import pytest

from experiments import probe_v31, study
from tests.experiments.test_probe_v5 import SCALE, _flag
from tests.experiments.test_probe_v19 import _eval, v19_docs


def record_recipe(monkeypatch):
    """Record `probe_v31.run_seeds`' `toolkit` calls and its evaluations (arm, seed, policy,
    suites, episodes) instead of running them."""
    calls, evals = [], []
    monkeypatch.setattr(study, "toolkit", lambda out, *args: calls.append(args))
    monkeypatch.setattr(
        probe_v31, "evaluate", lambda out, arm, seed, policy, suites, s, w: evals.append(
            (arm, seed, policy, suites, s.eval_episodes))
    )  # fmt: skip
    return calls, evals


def test_it_runs_the_shipped_recipe_on_seed_2(tmp_path, monkeypatch):
    calls, evals = record_recipe(monkeypatch)
    out = tmp_path / "out"
    probe_v31.run_probe(out, SCALE, workers=1)
    collects = [c for c in calls if c[0] == "collect"]
    # probe v10's wide demos, the shipped policy's: collect seed 0, the 0.35 m expert
    assert [_flag(c, "--family") for c in collects] == ["columns", "cylinders"]
    assert {(_flag(c, "--seed"), _flag(c, "--expert-margin")) for c in collects} == {("0", "0.35")}
    assert all("--expert-slow" not in c for c in calls)
    ((bc,), (dagger,)) = ([c for c in calls if c[0] == k] for k in ("pretrain", "dagger"))
    assert (_flag(bc, "--out"), _flag(bc, "--seed"), _flag(bc, "--steps")) == (
        str(out / "bc-v31-s2"), "2", "6000")  # fmt: skip
    for flag in ("--modes", "--no-gru", "--augment", "--dodge-weight", "--mirror"):
        assert flag not in bc and flag not in dagger
    assert (_flag(dagger, "--init"), _flag(dagger, "--seed")) == (str(out / "bc-v31-s2"), "2")
    assert (_flag(dagger, "--iterations"), _flag(dagger, "--family")) == ("2", "cylinders")
    assert (_flag(dagger, "--expert-margin"), _flag(dagger, "--velocity-gain")) == ("0.35", "0.0")
    assert evals == [
        ("dagger-v31-it2", 2, str(out / "dagger-v31-s2-r1"), study.SUITES, 60),
        ("bc-v31", 2, str(out / "bc-v31-s2"), study.SUITES, 20),
    ]


@pytest.mark.parametrize(("fresh_wins", "replaces"), [(36, True), (32, False)])
def test_the_probe_tables_seed_2_beside_the_earlier_seeds(tmp_path, fresh_wins, replaces):
    out = tmp_path / "out"
    _eval(out, "dagger-v31-it2", 16, fresh_wins, seed=2)  # seen 80%
    _eval(out, "bc-v31", 12, 0, seed=2)  # seen 60%
    (out / "compute.jsonl").write_text(json.dumps({"command": "dagger", "seconds": 300}))
    docs = v19_docs(tmp_path)
    records = {
        "probe_v10": {"wide_by_seed": {"0": 0.69, "1": 0.62}},
        "probe_v11": {"by_seed": {"dagger-wide-it2": {"0": 0.77, "1": 0.70}}},
        "probe_v25": {"heldout_by_seed": {"dagger-v25-it2": {"0": 0.74, "1": 0.73}}},
    }
    for name, record in records.items():
        (docs / f"{name}.json").write_text(json.dumps(record))
    text = probe_v31.write_probe(out, docs, SCALE).read_text()
    names = [line.split(" | ")[0][2:] for line in text.splitlines() if line[:2] == "| "]
    assert [n for n in names if n != "arm"] == [
        "straight (seen)", "shipped (seen)", "dagger-v31-it2-s2 (seen)",
        "straight (fresh)", "shipped (fresh)", "dagger-v31-it2-s2 (fresh)"]  # fmt: skip
    assert (
        "probe v25 (channels-last): seed 0 74%, seed 1 73%; here (channels-last): seed 2 80%"
        in text
    )
    assert "BC alone (`bc-v31-s2`, the seen scenes): held-out 60% (probe v10's: seed 0 69%" in text
    pct = f"{fresh_wins / 40:.0%}"
    assert f"round 1 flies {pct} held-out and {pct} moved-start (dagger-v31-it2-s2)" in text
    assert "; the shipped policy 75% and 75%." in text
    data = json.loads((docs / "probe_v31.json").read_text())
    assert data["replaces"] == (["dagger-v31-it2-s2"] if replaces else [])
    assert ("would replace the shipped policy" in text) == replaces
    assert "Wall-clock minutes on 2 cores: dagger 5.0; 5 in all." in text
