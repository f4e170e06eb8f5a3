"""Probe v9: probe v7's two 6000-step BC recipes on the taut expert's labels, probe v8's
DAgger rounds from the velocity-free one, and the label-consistency figures. The `toolkit`
calls are recorded, not run."""

import json

from experiments import probe_v7, probe_v9, study
from tests.experiments.test_probe_v5 import SCALE, _flag
from tests.experiments.test_results import _eval, _flights

FIGURES = {
    "string-pulled": {"median": 0.08, "p95": 0.35, "over_0.2": 0.19, "states": 10},
    "taut": {"median": 0.003, "p95": 0.05, "over_0.2": 0.02, "states": 10},
}


def test_the_arms_are_probe_v7s_and_probe_v8s_recipes(tmp_path, monkeypatch):
    (tmp_path / "consistency.json").write_text(json.dumps(FIGURES))  # cached: not measured
    calls, evals = [], []
    monkeypatch.setattr(study, "toolkit", lambda out, *args: calls.append(args))
    monkeypatch.setattr(probe_v9, "evaluate", lambda out, arm, seed, p, *_: evals.append((arm, p)))
    probe_v9.run_probe(tmp_path, SCALE, workers=1)
    v7 = []
    monkeypatch.setattr(study, "toolkit", lambda out, *args: v7.append(args))
    for chain in ("bc-long", "bc-vel-long"):
        probe_v7.build_bc(tmp_path, chain, SCALE, ["--workers", "1"])
    # The same commands as probe v7's, then probe v8's: only the expert's code differs.
    probe_v7.build_bc(tmp_path, "bc-long", SCALE, ["--workers", "1"])  # resumed: skipped
    free = tmp_path / "demos-free-columns-cylinders"
    w = ["--workers", "1"]
    study.dagger_rounds(
        tmp_path, tmp_path / "bc-long-s0", free, SCALE, 0, w, name="dagger-taut-long"
    )
    assert calls == v7
    pretrains = [c for c in calls if c[0] == "pretrain"]
    assert [_flag(c, "--steps") for c in pretrains] == ["6000", "6000", "6000"]
    daggers = [c for c in calls if c[0] == "dagger"]
    assert [_flag(c, "--velocity-gain") for c in daggers] == ["0.0"] * len(SCALE.rounds)
    assert _flag(daggers[0], "--init") == str(tmp_path / "bc-long-s0")
    last = str(tmp_path / f"dagger-taut-long-s0-r{len(SCALE.rounds)}")
    assert evals == [
        ("straight", "straight"),
        ("expert", "expert"),
        ("bc-taut-long", str(tmp_path / "bc-long-s0")),
        ("bc-taut-vel-long", str(tmp_path / "bc-vel-long-s0")),
        ("dagger-taut-long", last),
        ("dagger-taut-long-it2", str(tmp_path / "dagger-taut-long-s0-r1")),
    ]


def test_the_probe_writes_consistency_and_probe_v7s_reference_rows(tmp_path):
    (tmp_path / "consistency.json").write_text(json.dumps(FIGURES))
    for arm, wins in (("straight", 1), ("expert", 4), ("bc-taut-long", 3)):
        _eval(tmp_path, arm, wins)
    docs = tmp_path / "docs"
    docs.mkdir()
    rows = {"heldout/boxes": {"episodes": 20, "success_rate": 0.55, "success_ci": [0.3, 0.7]}}
    v7_loss = {"step": 6000, "train_loss": 0.0022, "val_loss": 0.0046}
    v7 = {"arms": {"bc-long": {"rows": rows}}, "losses": {"bc-long": v7_loss}}
    (docs / "probe_v7.json").write_text(json.dumps(v7))
    run = tmp_path / "bc-long-s0"
    run.mkdir()
    row = {"step": 6000, "train_loss": 0.002, "val_loss": 0.004}
    (run / "metrics.jsonl").write_text(json.dumps(row) + "\n")
    text = probe_v9.write_probe(tmp_path, docs, SCALE).read_text()
    assert "| string-pulled | 0.080 | 0.350 | 19.0% |" in text
    assert "| taut | 0.003 | 0.050 | 2.0% |" in text
    table = {line.split(" | ")[0][2:]: line for line in text.splitlines() if line[:2] == "| "}
    assert {"straight", "expert", "bc-taut-long", "bc-long (v7)"} <= set(table)
    assert table["bc-taut-long"].endswith("| 75% |")
    # boxes: probe v7's 55% beats this run's straight line (1 of 4).
    assert "**55% [30, 70]**" in table["bc-long (v7)"] and table["bc-long (v7)"].endswith("55% |")
    assert "- bc-taut-long: step 6000, 0.0020, 0.0040 (0.0022, 0.0046)" in text
    data = json.loads((docs / "probe_v9.json").read_text())
    assert data["consistency"] == FIGURES
    assert "curve" not in text  # no DAgger round has run


def test_the_dagger_curve_sits_beside_probe_v8s(tmp_path):
    (tmp_path / "consistency.json").write_text(json.dumps(FIGURES))
    for arm, wins in (("straight", 1), ("bc-taut-long", 3), ("dagger-taut-long-it2", 2),
                      ("dagger-taut-long", 4)):  # fmt: skip
        _eval(tmp_path, arm, wins)
    _flights(tmp_path / "dagger-taut-long-s0-r1", (0.5, 0.75))
    docs = tmp_path / "docs"
    docs.mkdir()
    v8 = {
        "curve": {"0": 0.64, "2": 0.71, "3": 0.62},
        "learner_success": {"dagger-long": {"1": [0.6]}},
    }
    (docs / "probe_v8.json").write_text(json.dumps(v8))
    text = probe_v9.write_probe(tmp_path, docs, SCALE).read_text()
    table = {line.split(" | ")[0][2:]: line for line in text.splitlines() if line[:2] == "| "}
    assert "dagger-taut-long" in table and "dagger-taut-long-it2" not in table
    assert "- iteration 0: 75% (64%)" in text and "- iteration 2: 50% (71%)" in text
    assert "- iteration 3: 100% (62%)" in text
    assert "per DAgger iteration: 50%, 75% (probe v8: 60%)" in text
    data = json.loads((docs / "probe_v9.json").read_text())
    assert data["curve"] == {"0": 0.75, "2": 0.5, "3": 1.0}
    assert data["learner_success"]["dagger-taut-long"] == {"1": [0.5, 0.75]}
