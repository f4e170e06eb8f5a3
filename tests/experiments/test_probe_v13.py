"""Probe v13: probe v10's BC recipe at 12000 steps, then the shipped policy's DAgger round 1
from it, then the same BC with augmentation. The `toolkit` calls are recorded, not run."""

import json

from experiments import probe_v13, study
from experiments.results import ROW_ORDER
from tests.experiments.test_probe_v5 import SCALE, _flag
from tests.experiments.test_results import _eval


def _losses(run, val_by_step):
    run.mkdir(parents=True)
    rows = [{"step": k, "train_loss": 0.001, "val_loss": v} for k, v in val_by_step.items()]
    (run / "metrics.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows))


def test_the_dagger_round_starts_from_the_bc_with_the_lower_validation_loss(tmp_path, monkeypatch):
    calls, evals = [], []
    monkeypatch.setattr(study, "toolkit", lambda out, *args: calls.append(args))
    monkeypatch.setattr(
        probe_v13, "evaluate", lambda out, arm, seed, policy, *a: evals.append((arm, policy))
    )
    out = tmp_path / "out"
    probe_v13.run_probe(out, SCALE, workers=1)
    collects = [c for c in calls if c[0] == "collect"]
    assert [_flag(c, "--family") for c in collects] == ["columns", "cylinders"]
    assert {_flag(c, "--expert-margin") for c in collects} == {"0.35"}  # probe v10's wide demos
    bc = [c for c in calls if c[0] == "pretrain"]
    assert [_flag(c, "--out") for c in bc] == [
        str(out / "bc-wide-12k-s0"),
        str(out / "bc-wide-aug-s0"),
    ]
    # Each arm changes one thing in probe v10's recipe: the steps, or the augmentation.
    assert [_flag(c, "--steps") for c in bc] == ["12000", "6000"]
    assert ["--augment" in c for c in bc] == [False, True]
    for c in bc:
        assert (_flag(c, "--schedule"), _flag(c, "--seed"), _flag(c, "--lr")) == (
            "cosine",
            "0",
            "0.0003",
        )
        assert _flag(c, "--dataset") == str(out / "demos-wide")
    (dagger,) = [c for c in calls if c[0] == "dagger"]
    assert _flag(dagger, "--init") == str(out / "bc-wide-12k-s0")
    assert _flag(dagger, "--dataset") == str(out / "demos-wide")
    assert _flag(dagger, "--out") == str(out / "dagger-12k-s0-r1")
    # the shipped policy's round 1: the same seed, family, radius and relabelling expert
    assert (_flag(dagger, "--seed"), _flag(dagger, "--family")) == ("0", "cylinders")
    assert (_flag(dagger, "--fallback-step"), _flag(dagger, "--steps")) == ("1.0", "10")
    assert (_flag(dagger, "--expert-margin"), _flag(dagger, "--velocity-gain")) == ("0.35", "0.0")
    assert evals == [
        ("straight", "straight"),
        ("bc-wide-12k", str(out / "bc-wide-12k-s0")),
        ("dagger-12k-it2", str(out / "dagger-12k-s0-r1")),
        ("bc-wide-aug", str(out / "bc-wide-aug-s0")),
    ]


def test_the_probe_writes_its_table_losses_and_references(tmp_path):
    out = tmp_path / "out"
    for arm, wins in (("straight", 1), ("bc-wide-12k", 2), ("bc-wide-aug", 3),
                      ("dagger-12k-it2", 4)):  # fmt: skip
        _eval(out, arm, wins)
    _losses(out / "bc-wide-12k-s0", {100: 0.02, 6000: 0.0061, 9000: 0.0052, 12000: 0.0055})
    _losses(out / "bc-wide-aug-s0", {100: 0.02, 6000: 0.0070, 12000: 0.0060})
    docs = tmp_path / "docs"
    docs.mkdir()
    v10 = {
        "wide_by_seed": {"0": 0.69, "1": 0.62},
        "losses": {"bc-taut-wide": {"step": 6000, "train_loss": 0.0021, "val_loss": 0.0064}},
    }
    row = {"episodes": 20, "success_rate": 0.6, "success_ci": [0.39, 0.78]}
    v12 = {"arms": {"shipped": {"rows": {r: row for r in ROW_ORDER}}}}
    (docs / "probe_v10.json").write_text(json.dumps(v10))
    (docs / "probe_v12.json").write_text(json.dumps(v12))
    text = probe_v13.write_probe(out, docs, SCALE).read_text()
    table = {line.split(" | ")[0][2:]: line for line in text.splitlines() if line[:2] == "| "}
    assert table["bc-wide-12k"].endswith("| 50% |")
    assert table["dagger-12k-it2"].endswith("| 100% |")
    assert table["shipped (v12)"].endswith("| 60% |")
    assert "(the same seeds and scenes) from `bc-wide-12k`." in text
    assert "seed 0 (6000 steps) flew 69% held-out" in text
    assert (
        "- bc-wide-12k: best 0.0052 at step 9000 (ran to step 12000); 0.0061 at step 6000" in text
    )
    assert "- bc-taut-wide (6000 steps): last 0.0064 at step 6000" in text
    data = json.loads((docs / "probe_v13.json").read_text())
    assert data["losses"]["bc-wide-aug"]["best_step"] == 12000
    assert data["heldout"] == {"bc-wide-12k": 0.5, "bc-wide-aug": 0.75, "dagger-12k-it2": 1.0}
