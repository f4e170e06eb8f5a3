"""Probe v14: probe v10's BC recipe with camera augmentation, then the shipped policy's
DAgger round 1 from it. The `toolkit` calls are recorded, not run."""

import json

from experiments import probe_v14, study
from experiments.results import ROW_ORDER
from tests.experiments.test_probe_v5 import SCALE, _flag
from tests.experiments.test_probe_v13 import _losses, reference_docs, run_recorded
from tests.experiments.test_results import _eval, _flights


def test_the_shipped_chain_runs_from_an_augmented_bc(tmp_path, monkeypatch):
    out, calls, evals = run_recorded(probe_v14, tmp_path, monkeypatch)
    (bc,) = [c for c in calls if c[0] == "pretrain"]
    # probe v10's recipe, augmented
    assert _flag(bc, "--out") == str(out / "bc-wide-aug-s0")
    assert _flag(bc, "--dataset") == str(out / "demos-wide")
    assert _flag(bc, "--schedule") == "cosine"
    assert (_flag(bc, "--seed"), _flag(bc, "--lr")) == ("0", "0.0003")
    assert "--augment" in bc
    (dagger,) = [c for c in calls if c[0] == "dagger"]
    assert _flag(dagger, "--init") == str(out / "bc-wide-aug-s0")
    assert _flag(dagger, "--dataset") == str(out / "demos-wide")
    assert _flag(dagger, "--out") == str(out / "dagger-aug-s0-r1")
    # the shipped policy's round 1: the same seed, family, radius and relabelling expert,
    # retrained without augmentation
    assert (_flag(dagger, "--seed"), _flag(dagger, "--family")) == ("0", "cylinders")
    assert (_flag(dagger, "--fallback-step"), _flag(dagger, "--steps")) == ("1.0", "10")
    assert (_flag(dagger, "--expert-margin"), _flag(dagger, "--velocity-gain")) == ("0.35", "0.0")
    assert "--augment" not in dagger
    # the ensemble: the shipped policy and the augmented chain's end
    (ensemble,) = [c for c in calls if c[0] == "ensemble"]
    assert ensemble == ("ensemble", str(study.SHIPPED), str(out / "dagger-aug-s0-r1"), "--out",
                        str(out / "ensemble-lineages"))  # fmt: skip
    assert evals == [
        ("straight", "straight"),
        ("bc-wide-aug", str(out / "bc-wide-aug-s0")),
        ("dagger-aug-it2", str(out / "dagger-aug-s0-r1")),
        ("ensemble-lineages", str(out / "ensemble-lineages")),
    ]


def test_the_probe_writes_its_table_losses_and_references(tmp_path):
    out = tmp_path / "out"
    arms = (("straight", 1), ("bc-wide-aug", 3), ("dagger-aug-it2", 4), ("ensemble-lineages", 2))
    for arm, wins in arms:
        _eval(out, arm, wins)
    _losses(out / "bc-wide-aug-s0", {100: 0.02, 3000: 0.0051, 6000: 0.0055})
    _flights(out / "dagger-aug-s0-r1", (0.75, 0.5))
    low = {"episodes": 20, "success_rate": 0.4, "success_ci": [0.19, 0.64]}
    v13 = {"arms": {"bc-wide-12k": {"rows": {r: low for r in ROW_ORDER}}}}
    docs = reference_docs(tmp_path, probe_v13=v13)
    text = probe_v14.write_probe(out, docs, SCALE).read_text()
    table = {line.split(" | ")[0][2:]: line for line in text.splitlines() if line[:2] == "| "}
    assert table["bc-wide-aug"].endswith("| 75% |")
    assert table["dagger-aug-it2"].endswith("| 100% |")
    assert table["ensemble-lineages"].endswith("| 50% |")
    assert table["shipped (v12)"].endswith("| 60% |")
    assert table["bc-wide-12k (v13)"].endswith("| 40% |")
    assert "with `--augment`" in text
    assert "seed 0 (the same recipe without augmentation) flew 69% held-out" in text
    assert "- bc-wide-aug: best 0.0051 at step 3000 (training loss 0.0005" in text
    assert "- bc-taut-wide: last 0.0064 at step 6000 (training loss 0.0021)" in text
    assert "per iteration on new training scenes: 75%, 50% (the shipped policy's round 1: " \
        "83%, 54%)" in text  # fmt: skip
    data = json.loads((docs / "probe_v14.json").read_text())
    assert data["losses"]["bc-wide-aug"]["best_step"] == 3000
    assert data["heldout"] == {"bc-wide-aug": 0.75, "dagger-aug-it2": 1.0, "ensemble-lineages": 0.5}
