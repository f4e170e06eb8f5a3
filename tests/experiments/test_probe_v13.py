"""Probe v13: probe v10's BC recipe at 12000 steps, then the shipped policy's DAgger round 1
from it. The `toolkit` calls are recorded, not run."""

import json

from experiments import probe_v13, study
from experiments.results import ROW_ORDER
from tests.experiments.test_probe_v5 import SCALE, _flag
from tests.experiments.test_results import _eval, _flights


def _losses(run, val_by_step, samples_per_s=640.0):
    run.mkdir(parents=True)
    rows = [
        {"step": k, "train_loss": v / 10, "val_loss": v, "samples_per_s": samples_per_s}
        for k, v in val_by_step.items()
    ]
    (run / "metrics.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows))
    (run / "config.json").write_text(json.dumps({"bc": {"batch_size": 64, "eval_every": 100}}))


def run_recorded(
    probe, tmp_path, monkeypatch, families=("columns", "cylinders"), margin="0.35", runner=None
):
    """Run `probe.run_probe` with its `toolkit` calls and evaluations (made in `runner`,
    the probe's module unless it delegates) recorded; check that it collects the wide demos
    of `families` (probe v10's at the 0.35 m `margin`). Returns (out, calls, evals)."""
    calls, evals = [], []
    for module in (study, probe):
        if hasattr(module, "toolkit"):
            monkeypatch.setattr(module, "toolkit", lambda out, *args: calls.append(args))
    monkeypatch.setattr(
        runner or probe, "evaluate", lambda out, arm, seed, policy, *a: evals.append((arm, policy))
    )
    out = tmp_path / "out"
    probe.run_probe(out, SCALE, workers=1)
    collects = [c for c in calls if c[0] == "collect"]
    assert [_flag(c, "--family") for c in collects] == list(families)
    assert {_flag(c, "--seed") for c in collects} == {"0"}
    assert {_flag(c, "--expert-margin") for c in collects} == {margin}
    return out, calls, evals


def reference_docs(tmp_path, **extra):
    """docs/ with the probe v10-v12 records that the later probes quote (v10's
    `bc-taut-wide` 69% and 62% held-out, v11's round-1 flights 83% and 54%, v12's shipped
    policy 60% on every row), and `extra` records by name."""
    docs = tmp_path / "docs"
    docs.mkdir()
    loss = {"step": 6000, "train_loss": 0.0021, "val_loss": 0.0064}
    v10 = {"wide_by_seed": {"0": 0.69, "1": 0.62}, "losses": {"bc-taut-wide": loss}}
    row = {"episodes": 20, "success_rate": 0.6, "success_ci": [0.39, 0.78]}
    v12 = {"arms": {"shipped": {"rows": {r: row for r in ROW_ORDER}}}}
    v11 = {"learner_success": {"0": {"1": [0.83, 0.54]}}}
    records = {"probe_v10": v10, "probe_v11": v11, "probe_v12": v12, **extra}
    for name, data in records.items():
        (docs / f"{name}.json").write_text(json.dumps(data))
    return docs


def test_the_shipped_chain_runs_with_twice_the_bc_steps(tmp_path, monkeypatch):
    out, calls, evals = run_recorded(probe_v13, tmp_path, monkeypatch)
    (bc,) = [c for c in calls if c[0] == "pretrain"]
    # probe v10's recipe but the steps
    assert _flag(bc, "--out") == str(out / "bc-wide-12k-s0")
    assert _flag(bc, "--dataset") == str(out / "demos-wide")
    assert (_flag(bc, "--steps"), _flag(bc, "--schedule")) == ("12000", "cosine")
    assert (_flag(bc, "--seed"), _flag(bc, "--lr")) == ("0", "0.0003")
    assert "--augment" not in bc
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
    ]


def test_the_probe_writes_its_table_losses_and_references(tmp_path):
    out = tmp_path / "out"
    for arm, wins in (("straight", 1), ("bc-wide-12k", 2), ("dagger-12k-it2", 4)):
        _eval(out, arm, wins)
    # a resumed run logs step 9000 twice: its time counts once
    _losses(out / "bc-wide-12k-s0", {100: 0.02, 6000: 0.0061, 9000: 0.0052, 12000: 0.0055})
    with (out / "bc-wide-12k-s0" / "metrics.jsonl").open("a") as f:
        f.write(json.dumps({"step": 9000, "train_loss": 0.001, "samples_per_s": 640.0}) + "\n")
    _flights(out / "dagger-12k-s0-r1", (0.75, 0.25))
    docs = reference_docs(tmp_path)
    text = probe_v13.write_probe(out, docs, SCALE).read_text()
    table = {line.split(" | ")[0][2:]: line for line in text.splitlines() if line[:2] == "| "}
    assert table["bc-wide-12k"].endswith("| 50% |")
    assert table["dagger-12k-it2"].endswith("| 100% |")
    assert table["shipped (v12)"].endswith("| 60% |")
    assert "(the same seeds and scenes) from `bc-wide-12k`." in text
    assert "seed 0 (6000 steps) flew 69% held-out" in text
    # 4 metrics rows of 6400 samples at 640 samples/s: 40 s
    assert (
        "- bc-wide-12k: best 0.0052 at step 9000 (training loss 0.0005; ran to step 12000 in "
        "0.7 min); 0.0061 at step 6000" in text
    )
    assert "- bc-taut-wide (6000 steps): last 0.0064 at step 6000" in text
    assert "per iteration on new training scenes: 75%, 25% (the shipped policy's round 1: " \
        "83%, 54%)" in text  # fmt: skip
    data = json.loads((docs / "probe_v13.json").read_text())
    assert data["losses"]["bc-wide-12k"]["best_step"] == 9000
    assert data["heldout"] == {"bc-wide-12k": 0.5, "dagger-12k-it2": 1.0}
