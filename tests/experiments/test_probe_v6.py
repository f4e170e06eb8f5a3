"""Probe v6: its baseline is the study's chain, its wide arm runs the same commands with
`forest` in place of `cylinders`, and its compute rows are told apart from probe v5's in the
run directory they share. The `toolkit` calls are recorded, not run."""

import json

from experiments import probe_v5, probe_v6, study
from tests.experiments.test_probe_v5 import SCALE, _flag, _record
from tests.experiments.test_results import _eval


def _swap(call: tuple, old: str, new: str) -> tuple:
    return tuple(a.replace(old, new) for a in call)


def test_the_wide_chain_is_the_study_chain_with_forest_scenes(tmp_path, monkeypatch):
    calls, evals = _record(monkeypatch)
    monkeypatch.setattr(probe_v6, "evaluate", lambda out, arm, s, p, suites, *_: evals.append(
        (arm, p, suites)))  # fmt: skip
    probe_v6.run_probe(tmp_path, SCALE, workers=1)
    study_calls = []
    monkeypatch.setattr(study, "toolkit", lambda out, *args: study_calls.append(args))
    w = ["--workers", "1"]
    study.dagger_rounds(tmp_path, tmp_path / "bc-s0", tmp_path / "demos", SCALE, 0, w)
    wide = [c for c in calls if c[0] == "dagger" and "forest" in _flag(c, "--out")]
    base = [c for c in calls if c[0] == "dagger" and "forest" not in _flag(c, "--out")]
    assert base == study_calls  # the study's own rounds, so probe v5's runs are reused
    # The wide rounds differ only in their scenes and in the runs they read and write.
    renamed = [_swap(c, "/dagger-s0", "/dagger-forest-s0") for c in study_calls]
    renamed = [_swap(c, "/bc-s0", "/bc-forest-s0") for c in renamed]
    renamed = [_swap(c, "/demos", "/demos-columns-forest") for c in renamed]
    assert wide == [_swap(c, "cylinders", "forest") for c in renamed]
    collects = [c for c in calls if c[0] == "collect"]
    assert [_flag(c, "--family") for c in collects] == ["columns", "forest", "columns", "cylinders"]
    assert len({_flag(c, "--episodes") for c in collects}) == 1  # as many flights
    pretrains = [c for c in calls if c[0] == "pretrain"]
    assert _swap(pretrains[0], "/bc-forest-s0", "/bc-s0") == _swap(
        pretrains[1], "/demos", "/demos-columns-forest"
    )  # the same BC recipe
    assert {arm: p for arm, p, _ in evals} == {
        "straight": "straight",
        "bc-forest": str(tmp_path / "bc-forest-s0"),
        "dagger-forest": str(tmp_path / "dagger-forest-s0-r2"),
        "bc": str(tmp_path / "bc-s0"),
        "dagger": str(tmp_path / "dagger-s0-r2"),
    }
    # Every command of the wide chain is counted as this probe's compute, none of v5's.
    assert all(probe_v6.owns({"args": list(c)}) for c in calls if c in wide)
    assert not any(probe_v6.owns({"args": list(c)}) for c in base)


def test_more_seeds_run_the_wide_chain_only(tmp_path, monkeypatch):
    calls, evals = _record(monkeypatch)
    monkeypatch.setattr(probe_v6, "evaluate", lambda out, arm, seed, *_: evals.append(
        (arm, seed)))  # fmt: skip
    probe_v6.run_probe(tmp_path, SCALE, workers=1, seeds=(0, 1))
    trained = [(c[0], _flag(c, "--out"), _flag(c, "--seed")) for c in calls
               if c[0] in ("pretrain", "dagger")]  # fmt: skip
    assert ("pretrain", str(tmp_path / "bc-forest-s1"), "1") in trained
    assert ("dagger", str(tmp_path / "dagger-forest-s1-r2"), "11") in trained
    assert not any("-s1" in out for _, out, _ in trained if "forest" not in out)
    assert sorted(evals) == sorted([("straight", 0), ("bc", 0), ("dagger", 0)] + [
        (a, k) for a in ("bc-forest", "dagger-forest") for k in (0, 1)])  # fmt: skip


def test_probe_table_and_the_compute_of_each_probe(tmp_path):
    for arm, wins in (("straight", 2), ("dagger", 3), ("dagger-forest", 4)):
        _eval(tmp_path, arm, wins)
    for name, xs in (("dagger", (0.5, 0.75)), ("dagger-forest", (0.25, 1.0))):
        run = tmp_path / f"{name}-s0-r1"
        run.mkdir()
        rows = [json.dumps({"iteration": k, "learner_success": x}) for k, x in enumerate(xs, 1)]
        (run / "metrics.jsonl").write_text("\n".join(rows))
    rows = [
        {"command": "eval", "out": str(tmp_path / "eval/bc-0/train"), "seconds": 60.0},
        {"command": "dagger", "out": str(tmp_path / "dagger-forest-s0-r1"), "seconds": 120.0},
        {
            "command": "dataset",
            "out": None,
            "args": ["dataset", "merge", "x/demos-forest"],
            "seconds": 6.0,
        },  # fmt: skip
        {"command": "dagger", "out": str(tmp_path / "dagger-s0-r1"), "seconds": 600.0},
    ]
    (tmp_path / "compute.jsonl").write_text("\n".join(map(json.dumps, rows)))
    text = probe_v6.write_probe(tmp_path, tmp_path, SCALE).read_text()
    table = {line.split(" | ")[0][2:]: line for line in text.splitlines() if line[:2] == "| "}
    assert "straight" not in table["dagger"] and table["dagger"].endswith("| 75% |")
    assert table["dagger-forest"].endswith("| 100% |") and "bc-forest" not in table
    assert "- dagger, seed 0: 50%, 75%" in text and "- dagger-forest, seed 0: 25%, 100%" in text
    assert "- dagger-forest: seed 0 100%" in text
    assert "own commands: eval 1.0, dagger 2.0, dataset 0.1; 3 in all." in text
    data = json.loads((tmp_path / "probe_v6.json").read_text())
    assert data["arms"]["dagger-forest"]["rows"]["heldout/walls"]["success_rate"] == 1.0
    # Probe v5's writer counts the rest of the directory: the study chain's 10 minutes.
    probe_v5.write_probe(tmp_path, tmp_path, SCALE)
    assert json.loads((tmp_path / "probe_v5.json").read_text())["minutes"] == {"dagger": 10.0}
