"""Probe v23: probe v10's BC recipe and the shipped policy's DAgger round 1 on labels from
the 0.5 m expert. The `toolkit` calls are recorded, not run."""

import json

from experiments import probe_v23
from tests.experiments.test_probe_v5 import SCALE, _flag
from tests.experiments.test_probe_v13 import _losses, reference_docs, run_recorded
from tests.experiments.test_results import _eval, _flights, crash_path, write_crashes


def test_the_demos_and_every_relabel_come_from_the_wider_expert(tmp_path, monkeypatch):
    out, calls, evals = run_recorded(probe_v23, tmp_path, monkeypatch, margin="0.5")
    demos = str(out / "demos-m50")
    collects = [c for c in calls if c[0] == "collect"]
    assert [_flag(c, "--out") for c in collects] == [
        str(out / "demos-m50-columns"), str(out / "demos-m50-cylinders")]  # fmt: skip
    # probe v10's flights: the same noise, velocity-free labels
    assert {(_flag(c, "--action-noise"), _flag(c, "--velocity-gain")) for c in collects} == {
        (str(SCALE.noise), "0.0")}  # fmt: skip
    chain = [c for c in calls if c[0] in ("pretrain", "dagger")]
    assert [(c[0], _flag(c, "--out")) for c in chain] == [
        ("pretrain", str(out / "bc-m50-s0")), ("dagger", str(out / "dagger-m50-s0-r1")),
        ("pretrain", str(out / "bc-m50-s1")), ("dagger", str(out / "dagger-m50-s1-r1")),
    ]  # fmt: skip
    for bc, seed in zip(chain[::2], ("0", "1"), strict=True):
        assert (_flag(bc, "--dataset"), _flag(bc, "--seed")) == (demos, seed)
        assert (_flag(bc, "--schedule"), _flag(bc, "--lr")) == ("cosine", "0.0003")
        # the one change is the labels: the recipe's flags are the shipped ones
        for flag in ("--modes", "--no-gru", "--augment", "--dodge-weight"):
            assert flag not in bc
    for dagger, seed in zip(chain[1::2], ("0", "1"), strict=True):
        assert _flag(dagger, "--init") == str(out / f"bc-m50-s{seed}")
        assert (_flag(dagger, "--seed"), _flag(dagger, "--family")) == (seed, "cylinders")
        assert (_flag(dagger, "--expert-margin"), _flag(dagger, "--velocity-gain")) == (
            "0.5", "0.0")  # fmt: skip
    runs = {f"{a}{s}": str(out / f"{a}-m50-s{s}{r}") for a, r in (("bc", ""), ("dagger", "-r1"))
            for s in "01"}  # fmt: skip
    assert evals == [
        ("straight", "straight"),
        *[x for s in "01" for x in (
            ("dagger-m50-it2", runs[f"dagger{s}"]), ("bc-m50", runs[f"bc{s}"]),
            ("dagger-m50-it2-labelled", runs[f"dagger{s}"]))],
    ]  # fmt: skip


def test_the_labelled_flights_use_the_wider_expert_on_the_train_row(tmp_path, monkeypatch):
    monkeypatch.setattr(probe_v23, "collect_demos", lambda out, name, *a, **k: out / name)
    monkeypatch.setattr(probe_v23, "run_pretrain", lambda out, run, *a: run)
    monkeypatch.setattr(probe_v23, "dagger_rounds", lambda out, bc, *a, **k: bc)
    seen = []
    monkeypatch.setattr(probe_v23, "evaluate", lambda *a: seen.append(a))
    probe_v23.run_probe(tmp_path, SCALE, workers=1, seeds=(1,))
    labelled = [a for a in seen if a[1].endswith("-labelled")]
    ((_, arm, seed, _, suites, s, _, with_labels),) = labelled
    assert (arm, seed, suites, with_labels) == ("dagger-m50-it2-labelled", 1, ("train",), True)
    assert (s.expert_margin, s.velocity_gain) == (0.5, 0.0)
    # the policies are evaluated with the scale's own settings
    assert {a[5].expert_margin for a in seen if a not in labelled} == {SCALE.expert_margin}


def test_the_probe_writes_its_table_seeds_losses_crashes_and_references(tmp_path):
    out = tmp_path / "out"
    for arm, wins in (("straight", 1), ("bc-m50", 2), ("dagger-m50-it2", 4)):
        _eval(out, arm, wins)
    from toolkit.eval.suites import suite_rows

    scenes = suite_rows("train", 2)["train/columns"]
    where = out / "eval" / "dagger-m50-it2-labelled-0" / "train"
    write_crashes(where, [crash_path(scenes[0], 30)])
    steps = len(crash_path(scenes[0], 30)) - 1
    pair = {"actions": [[0.5, 0.1, 0.0]] * steps, "expert": [[0.3, 0.6, 0.0]] * steps}
    (where / "labels.json").write_text(json.dumps({"train/columns#0": pair}))
    results = json.loads((where / "results.json").read_text())
    for e, mse in zip(results["episodes"], (0.02, 0.06), strict=True):
        e["label_mse"] = mse
    (where / "results.json").write_text(json.dumps(results))
    _losses(out / "bc-m50-s0", {100: 0.02, 6000: 0.0061})
    _flights(out / "dagger-m50-s0-r1", (0.9, 0.7))
    docs = reference_docs(
        tmp_path,
        probe_v11={
            "by_seed": {"dagger-wide-it2": {"0": 0.77}},
            "learner_success": {"0": {"1": [0.83, 0.54]}},
        },
    )
    text = probe_v23.write_probe(out, docs, SCALE).read_text()
    assert text.startswith("# Probe v23: the shipped recipe on labels from the 0.5 m expert")
    table = {line.split(" | ")[0][2:]: line for line in text.splitlines() if line[:2] == "| "}
    assert table["bc-m50"].endswith("| 50% |")
    assert table["dagger-m50-it2"].endswith("| 100% |")
    assert "one change: the expert's margin is 0.5 m instead, in the demos" in text
    assert "(in brackets the 0.35 m recipe, on the same seed)" in text
    assert "- dagger-m50-it2: seed 0 100% (77%); brackets: probe v11's round 1 from it" in text
    assert "- bc-m50 (seed 0): best 0.0061 at step 6000" in text
    assert "0.35 m labels (seed 0): last 0.0064 at step 6000 (training loss 0.0021)" in text
    assert "seed 0: 90%, 70% (the shipped policy's round 1: 83%, 54%)" in text
    assert "- dagger-m50-it2-labelled: 1 crashes; over the last second" in text
    assert "dagger-m50-it2-labelled 0.040" in text  # the mean of the two episodes' MSE
    assert "against the 0.5 m expert's labels; probe v20's shipped policy: 0.044" in text
    data = json.loads((docs / "probe_v23.json").read_text())
    assert data["expert_margin"] == 0.5
    assert data["heldout_by_seed"] == {"bc-m50": {"0": 0.5}, "dagger-m50-it2": {"0": 1.0}}
    ((forward, side, label_forward, label_side),) = data["crash_labels"]["dagger-m50-it2-labelled"]
    assert side < label_side and forward > label_forward  # as flown and labelled above
