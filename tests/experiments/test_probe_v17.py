"""Probe v17: the shipped policy's DAgger round 1 at a third of the rate, at half the
updates and unchanged, from probe v14's and probe v16's BCs. The `toolkit` calls are
recorded, not run."""

import json

from experiments import probe_v17
from tests.experiments.test_probe_v5 import SCALE, _flag
from tests.experiments.test_probe_v13 import _losses, reference_docs, run_recorded
from tests.experiments.test_results import _eval, _flights


def test_the_round_runs_gentler_from_both_bcs_and_again_as_it_is(tmp_path, monkeypatch):
    # the gray demos, then the depth targets of the same flights for probe v16's BC
    out, calls, evals = run_recorded(probe_v17, tmp_path, monkeypatch, ("columns", "cylinders") * 2)
    demos = str(out / "demos-wide")
    bcs = [c for c in calls if c[0] == "pretrain"]
    assert [_flag(bc, "--out") for bc in bcs] == [
        str(out / "bc-wide-aug-s0"), str(out / "bc-depthaux-s0")]  # fmt: skip
    assert "--augment" in bcs[0] and "--depth-aux" not in bcs[0]  # probe v14's command
    assert _flag(bcs[1], "--depth-aux") == str(out / "demos-wide-depth")  # probe v16's
    assert {(_flag(bc, "--seed"), _flag(bc, "--schedule")) for bc in bcs} == {("0", "cosine")}
    daggers = [c for c in calls if c[0] == "dagger"]
    assert [(_flag(d, "--init"), _flag(d, "--out")) for d in daggers] == [
        (str(out / "bc-wide-aug-s0"), str(out / "dagger-gentle-aug-s0-r1")),
        (str(out / "bc-depthaux-s0"), str(out / "dagger-gentle-depthaux-s0-r1")),
        (str(out / "bc-depthaux-s0"), str(out / "dagger-short-depthaux-s0-r1")),
        (str(out / "bc-wide-aug-s0"), str(out / "dagger-short-aug-s0-r1")),
        (str(out / "bc-depthaux-s0"), str(out / "dagger-rerun-depthaux-s0-r1")),
    ]
    # one change each from the shipped round (the rate, or half the updates), or none
    default_lr, default_steps = str(SCALE.dagger_lr), str(SCALE.rounds[0].steps)
    assert [(_flag(d, "--lr"), _flag(d, "--steps")) for d in daggers] == [
        ("3e-05", default_steps), ("3e-05", default_steps),
        (default_lr, str(SCALE.rounds[0].steps // 2)),
        (default_lr, str(SCALE.rounds[0].steps // 2)),
        (default_lr, default_steps)]  # fmt: skip
    for d in daggers:  # the shipped round's scenes, radius and relabelling expert
        assert (_flag(d, "--dataset"), _flag(d, "--family"), _flag(d, "--seed")) == (
            demos, "cylinders", "0")  # fmt: skip
        assert (_flag(d, "--fallback-step"), _flag(d, "--expert-margin")) == ("1.0", "0.35")
    assert evals == [
        ("straight", "straight"),
        ("dagger-gentle-aug-it2", str(out / "dagger-gentle-aug-s0-r1")),
        ("dagger-gentle-depthaux-it2", str(out / "dagger-gentle-depthaux-s0-r1")),
        ("dagger-short-depthaux-it2", str(out / "dagger-short-depthaux-s0-r1")),
        ("dagger-short-aug-it2", str(out / "dagger-short-aug-s0-r1")),
        ("dagger-rerun-depthaux-it2", str(out / "dagger-rerun-depthaux-s0-r1")),
    ]


def test_the_probe_writes_each_variant_beside_its_bc_and_default_round(tmp_path):
    out = tmp_path / "out"
    for arm, wins in (("straight", 1), ("dagger-gentle-aug-it2", 3),
                      ("dagger-gentle-depthaux-it2", 4)):  # fmt: skip
        _eval(out, arm, wins)
    _flights(out / "dagger-gentle-aug-s0-r1", (0.75, 0.5))
    _losses(out / "bc-depthaux-s0", {3000: 0.0051, 6000: 0.0055})
    row = {"episodes": 20, "success_rate": 0.5, "success_ci": [0.3, 0.7]}
    v14 = {"arms": {"dagger-aug-it2": {"rows": {"heldout/boxes": row}}},
           "heldout": {"bc-wide-aug": 0.61, "dagger-aug-it2": 0.68}}  # fmt: skip
    best = {"best_val_loss": 0.0051, "best_step": 3000}
    v16 = {"heldout_by_seed": {"bc-depthaux": {"0": 0.67, "1": 0.69},
                               "dagger-depthaux-it2": {"0": 0.62}},
           "losses": {"bc-depthaux": {"0": best}}}  # fmt: skip
    docs = reference_docs(tmp_path, probe_v14=v14, probe_v16=v16)
    text = probe_v17.write_probe(out, docs, SCALE).read_text()
    table = {line.split(" | ")[0][2:]: line for line in text.splitlines() if line[:2] == "| "}
    assert table["dagger-gentle-aug-it2"].endswith("| 75% |")
    assert table["dagger-gentle-depthaux-it2"].endswith("| 100% |")
    assert "dagger-short-depthaux-it2" not in table  # not evaluated yet
    assert table["dagger-aug-it2 (v14)"].endswith("| 50% |")
    assert "- dagger-gentle-aug-it2: 75%; `bc-wide-aug` 61%, its default round " \
        "`dagger-aug-it2` 68%" in text  # fmt: skip
    assert "- dagger-gentle-depthaux-it2: 100%; `bc-depthaux` 67%, its default round " \
        "`dagger-depthaux-it2` 62%" in text  # fmt: skip
    assert "0.005100 at step 3000 (probe v16: 0.005100 at step 3000; ran to step 6000 in " \
        "0.3 min), the same run to six decimals." in text  # fmt: skip
    assert "`dagger-gentle-aug`'s learner-flight success per iteration" in text
    data = json.loads((docs / "probe_v17.json").read_text())
    assert data["heldout"] == {"dagger-gentle-aug-it2": 0.75, "dagger-gentle-depthaux-it2": 1.0}
