"""Probe v7: its forest arm is the shipped kind of BC (velocity-term labels, the study's BC
recipe) with `forest` in place of `cylinders`, and only that arm runs on more seeds. The
`toolkit` calls are recorded, not run."""

from experiments import probe_v7, study
from tests.experiments.test_probe_v5 import SCALE, _flag
from tests.experiments.test_probe_v6 import _swap
from tests.experiments.test_results import _eval


def _record(monkeypatch) -> tuple[list, list]:
    calls, evals = [], []
    monkeypatch.setattr(study, "toolkit", lambda out, *args: calls.append(args))
    monkeypatch.setattr(probe_v7, "evaluate", lambda out, arm, seed, p, *_: evals.append(
        (arm, seed, p)))  # fmt: skip
    return calls, evals


def test_the_wide_arm_changes_only_the_scenes(tmp_path, monkeypatch):
    calls, evals = _record(monkeypatch)
    probe_v7.run_probe(tmp_path, SCALE, workers=1, seeds=(0,))
    collects = [c for c in calls if c[0] == "collect"]
    # The columns demos are flown once and shared, as in the study.
    assert [_flag(c, "--family") for c in collects] == ["columns", "forest", "columns", "cylinders"]
    assert collects[0] == collects[2] and _swap(collects[1], "forest", "cylinders") == collects[3]
    assert {_flag(c, "--velocity-gain") for c in collects} == {"0.5"}  # the shipped labels
    assert {_flag(c, "--episodes") for c in collects} == {str(SCALE.demos_per_family)}
    forest, base = (c for c in calls if c[0] == "pretrain")
    assert _swap(_swap(forest, "forest-vel", "vel"), "forest", "cylinders") == base
    rebuilt = []
    monkeypatch.setattr(study, "toolkit", lambda out, *args: rebuilt.append(args))
    study.pretrain(tmp_path, tmp_path / "bc-vel-s0", tmp_path / "demos-columns-cylinders",
                   SCALE, 0)  # fmt: skip
    assert rebuilt == [base]  # the study's BC recipe
    assert [(a, k) for a, k, _ in evals] == [
        ("straight", 0), ("shipped", 0), ("bc-forest-vel", 0), ("bc-vel", 0)]  # fmt: skip
    assert evals[1][2] == str(study.SHIPPED)


def test_more_seeds_run_the_forest_arm_only(tmp_path, monkeypatch):
    calls, evals = _record(monkeypatch)
    probe_v7.run_probe(tmp_path, SCALE, workers=1, seeds=(0, 1))
    outs = [_flag(c, "--out") for c in calls if c[0] == "pretrain"]
    names = ("bc-forest-vel-s0", "bc-forest-vel-s1", "bc-vel-s0")
    assert outs == [str(tmp_path / n) for n in names]
    assert ("bc-forest-vel", 1) in [(a, k) for a, k, _ in evals]


def test_the_probe_table_and_per_seed_means(tmp_path):
    for arm, wins in (("straight", 2), ("shipped", 3), ("bc-forest-vel", 4)):
        _eval(tmp_path, arm, wins)
    text = probe_v7.write_probe(tmp_path, tmp_path, SCALE).read_text()
    table = {line.split(" | ")[0][2:]: line for line in text.splitlines() if line[:2] == "| "}
    assert set(table) == {"arm", "straight", "shipped", "bc-forest-vel"}  # bc-vel did not run
    assert table["bc-forest-vel"].endswith("| 100% |") and "straight" not in table["shipped"]
    assert "- bc-forest-vel: seed 0 100%" in text
