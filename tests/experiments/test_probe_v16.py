"""Probe v16: probe v10's BC recipe with an auxiliary depth head, then the shipped
policy's DAgger round 1 from it. The `toolkit` calls are recorded, not run."""

import json

from experiments import probe_v16
from tests.experiments.test_probe_v5 import SCALE, _flag
from tests.experiments.test_probe_v13 import _losses, reference_docs, run_recorded
from tests.experiments.test_results import _eval, _flights
from toolkit.agents.checkpoint import append_metrics


def _without(call, *flags):
    """A call's arguments less `flags` and their values."""
    drop = {i + k for i, a in enumerate(call) if a in flags for k in (0, 1)}
    return [a for i, a in enumerate(call) if i not in drop]


def test_the_shipped_chain_runs_with_the_depth_head(tmp_path, monkeypatch):
    # the gray demos, then the same flights rendered as depth
    out, calls, evals = run_recorded(probe_v16, tmp_path, monkeypatch, ("columns", "cylinders") * 2)
    collects = [c for c in calls if c[0] == "collect"]
    assert [_flag(c, "--image") for c in collects] == ["gray", "gray", "depth", "depth"]
    assert [_flag(c, "--out") for c in collects[2:]] == [
        str(out / "demos-wide-depth-columns"), str(out / "demos-wide-depth-cylinders")]  # fmt: skip
    # the same flights: every flag but the image and the output agrees
    for gray, depth in zip(collects[:2], collects[2:], strict=True):
        assert _without(gray, "--image", "--out") == _without(depth, "--image", "--out")
    demos, depth = str(out / "demos-wide"), str(out / "demos-wide-depth")
    assert [c[2] for c in calls if c[0] == "dataset"] == [demos, depth]
    bcs = [c for c in calls if c[0] == "pretrain"]
    assert [(_flag(bc, "--out"), _flag(bc, "--seed")) for bc in bcs] == [
        (str(out / "bc-depthaux-s0"), "0"), (str(out / "bc-depthaux-s1"), "1")]  # fmt: skip
    for bc in bcs:  # probe v10's recipe and the head
        assert _flag(bc, "--dataset") == demos
        assert (_flag(bc, "--schedule"), _flag(bc, "--lr")) == ("cosine", "0.0003")
        assert (_flag(bc, "--depth-aux"), _flag(bc, "--depth-weight")) == (depth, "1.0")
        assert "--augment" not in bc
    # the shipped policy's round 1 from seed 0's BC, which learns no depth
    (dagger,) = [c for c in calls if c[0] == "dagger"]
    assert (_flag(dagger, "--init"), _flag(dagger, "--out")) == (
        str(out / "bc-depthaux-s0"), str(out / "dagger-depthaux-s0-r1"))  # fmt: skip
    assert (_flag(dagger, "--dataset"), _flag(dagger, "--family")) == (demos, "cylinders")
    assert (_flag(dagger, "--fallback-step"), _flag(dagger, "--expert-margin")) == ("1.0", "0.35")
    assert "--depth-aux" not in dagger
    assert evals == [
        ("straight", "straight"),
        ("bc-depthaux", str(out / "bc-depthaux-s0")),
        ("bc-depthaux", str(out / "bc-depthaux-s1")),
        ("dagger-depthaux-it2", str(out / "dagger-depthaux-s0-r1")),
    ]


def test_the_probe_writes_its_table_losses_and_references(tmp_path):
    out = tmp_path / "out"
    for arm, wins in (("straight", 1), ("bc-depthaux", 3), ("dagger-depthaux-it2", 4)):
        _eval(out, arm, wins)
    _eval(out, "bc-depthaux", 1, seed=1)
    run = out / "bc-depthaux-s0"
    _losses(run, {100: 0.02, 3000: 0.0051, 6000: 0.0055})
    for row in ({"step": 100, "train_loss": 0.1, "depth_loss": 0.04},
                {"step": 6000, "train_loss": 0.001, "depth_loss": 0.006}):  # fmt: skip
        append_metrics(run, row)
    _flights(out / "dagger-depthaux-s0-r1", (0.75, 0.5))
    v11 = {"by_seed": {"dagger-wide-it2": {"0": 0.77, "1": 0.7}},
           "learner_success": {"0": {"1": [0.83, 0.54]}}}  # fmt: skip
    docs = reference_docs(tmp_path, probe_v11=v11)
    v10 = json.loads((docs / "probe_v10.json").read_text())
    seed1 = {"step": 6000, "train_loss": 0.0016, "val_loss": 0.0058}
    v10["losses"]["bc-taut-wide (seed 1)"] = seed1
    (docs / "probe_v10.json").write_text(json.dumps(v10))
    text = probe_v16.write_probe(out, docs, SCALE).read_text()
    table = {line.split(" | ")[0][2:]: line for line in text.splitlines() if line[:2] == "| "}
    assert table["bc-depthaux"].endswith("| 50% |")  # seeds 0 and 1 pooled
    assert table["dagger-depthaux-it2"].endswith("| 100% |")
    assert table["shipped (v12)"].endswith("| 60% |")
    assert "its MSE added at weight 1." in text
    assert "- bc-depthaux: seed 0 75% (69%), seed 1 25% (62%); brackets: probe v10's " in text
    assert "- dagger-depthaux-it2: seed 0 100% (77%); brackets: probe v11's round 1" in text
    assert "- bc-depthaux (seed 0): best 0.0051 at step 3000 (training loss 0.0005" in text
    assert "; depth MSE 0.0400 over the first logged steps, 0.0060 over the last" in text
    assert "bc-depthaux (seed 1)" not in text  # no metrics: not written
    assert "- bc-taut-wide (seed 0): last 0.0064 at step 6000 (training loss 0.0021)" in text
    assert "- bc-taut-wide (seed 1): last 0.0058 at step 6000 (training loss 0.0016)" in text
    assert "per iteration on new training scenes: 75%, 50% (the shipped policy's round 1: " \
        "83%, 54%)" in text  # fmt: skip
    data = json.loads((docs / "probe_v16.json").read_text())
    assert data["heldout_by_seed"] == {"bc-depthaux": {"0": 0.75, "1": 0.25},
                                       "dagger-depthaux-it2": {"0": 1.0}}  # fmt: skip
    assert data["losses"]["bc-depthaux"]["0"]["last_depth_loss"] == 0.006
    assert data["weight"] == 1.0
