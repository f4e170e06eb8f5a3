"""Probe v21: probe v10's BC recipe and the shipped policy's DAgger round 1 with the
steering labels weighed up. The `toolkit` calls are recorded, not run."""

import json

from experiments import probe_v21
from tests.experiments.test_probe_v5 import SCALE, _flag
from tests.experiments.test_probe_v13 import _losses, reference_docs, run_recorded
from tests.experiments.test_results import _eval, _flights, crash_path, write_crashes


def test_bc_and_every_dagger_retraining_weigh_the_steering_labels(tmp_path, monkeypatch):
    out, calls, evals = run_recorded(probe_v21, tmp_path, monkeypatch)
    demos = str(out / "demos-wide")
    chain = [c for c in calls if c[0] in ("pretrain", "dagger")]
    assert [(c[0], _flag(c, "--out")) for c in chain] == [
        ("pretrain", str(out / "bc-dodge-s0")), ("dagger", str(out / "dagger-dodge-s0-r1")),
        ("pretrain", str(out / "bc-dodge-s1")), ("dagger", str(out / "dagger-dodge-s1-r1")),
    ]  # fmt: skip
    # the one change, in BC and in DAgger's retraining
    assert {_flag(c, "--dodge-weight") for c in chain} == {"8.0"}
    for bc, seed in zip(chain[::2], ("0", "1"), strict=True):
        assert (_flag(bc, "--dataset"), _flag(bc, "--seed")) == (demos, seed)
        assert (_flag(bc, "--schedule"), _flag(bc, "--lr")) == ("cosine", "0.0003")
        assert "--modes" not in bc and "--no-gru" not in bc and "--augment" not in bc
    for dagger, seed in zip(chain[1::2], ("0", "1"), strict=True):
        assert _flag(dagger, "--init") == str(out / f"bc-dodge-s{seed}")
        assert (_flag(dagger, "--seed"), _flag(dagger, "--family")) == (seed, "cylinders")
        assert (_flag(dagger, "--expert-margin"), _flag(dagger, "--velocity-gain")) == (
            "0.35", "0.0")  # fmt: skip
    runs = {f"{a}{s}": str(out / f"{a}-dodge-s{s}{r}") for a, r in (("bc", ""), ("dagger", "-r1"))
            for s in "01"}  # fmt: skip
    assert evals == [
        ("straight", "straight"),
        ("shipped-labelled", str(probe_v21.SHIPPED)),
        *[x for s in "01" for x in (
            ("dagger-dodge-it2", runs[f"dagger{s}"]), ("bc-dodge", runs[f"bc{s}"]),
            ("bc-dodge-labelled", runs[f"bc{s}"]),
            ("dagger-dodge-it2-labelled", runs[f"dagger{s}"]))],
    ]  # fmt: skip
    calls.clear()
    probe_v21.run_probe(out, SCALE, workers=1, seeds=(1,))
    assert [_flag(c, "--out") for c in calls if c[0] == "pretrain"] == [str(out / "bc-dodge-s1")]


def test_the_probe_writes_its_table_seeds_losses_crashes_and_references(tmp_path):
    out = tmp_path / "out"
    for arm, wins in (("straight", 1), ("bc-dodge", 2), ("dagger-dodge-it2", 4)):
        _eval(out, arm, wins)
    from toolkit.eval.suites import suite_rows

    scenes = suite_rows("train", 2)["train/columns"]
    where = out / "eval" / "dagger-dodge-it2-labelled-0" / "train"
    write_crashes(where, [crash_path(scenes[0], 30)])
    steps = len(crash_path(scenes[0], 30)) - 1
    pair = {"actions": [[0.5, 0.4, 0.0]] * steps, "expert": [[0.3, 0.6, 0.0]] * steps}
    (where / "labels.json").write_text(json.dumps({"train/columns#0": pair}))
    results = json.loads((where / "results.json").read_text())
    for e, mse in zip(results["episodes"], (0.02, 0.04), strict=True):
        e["label_mse"] = mse
    (where / "results.json").write_text(json.dumps(results))
    _losses(out / "bc-dodge-s0", {100: 0.02, 6000: 0.0058})
    _flights(out / "dagger-dodge-s0-r1", (0.8, 0.6))
    docs = reference_docs(
        tmp_path,
        probe_v11={
            "by_seed": {"dagger-wide-it2": {"0": 0.77}},
            "learner_success": {"0": {"1": [0.83, 0.54]}},
        },
    )
    text = probe_v21.write_probe(out, docs, SCALE).read_text()
    table = {line.split(" | ")[0][2:]: line for line in text.splitlines() if line[:2] == "| "}
    assert table["bc-dodge"].endswith("| 50% |")
    assert table["dagger-dodge-it2"].endswith("| 100% |")
    assert "with `--dodge-weight 8`: each sample's loss weighs 1 + 8 x its label's part" in text
    assert "(in brackets the unweighted recipe, on the same seed)" in text
    assert "- dagger-dodge-it2: seed 0 100% (77%); brackets: probe v11's round 1 from it" in text
    assert "- bc-dodge (seed 0): best 0.0058 at step 6000" in text
    assert "unweighted (seed 0): last 0.0064 at step 6000 (training loss 0.0021)" in text
    assert "seed 0: 80%, 60% (the shipped policy's round 1: 83%, 54%)" in text
    assert (
        "- dagger-dodge-it2-labelled: 1 crashes; over the last second the flight was a median "
        "30 degrees" in text
    )
    assert "sideways (units of top speed) where the expert's labels said " in text
    assert "visited on train/columns (unweighted): dagger-dodge-it2-labelled 0.030" in text
    data = json.loads((docs / "probe_v21.json").read_text())
    assert data["dodge_weight"] == 8.0
    assert data["heldout_by_seed"] == {"bc-dodge": {"0": 0.5}, "dagger-dodge-it2": {"0": 1.0}}
    ((forward, side, label_forward, label_side),) = data["crash_labels"][
        "dagger-dodge-it2-labelled"
    ]
    assert side < label_side and forward > label_forward  # as flown and labelled above
    assert data["label_mse"]["shipped-labelled"] is None
