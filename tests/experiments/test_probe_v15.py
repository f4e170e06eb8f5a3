"""Probe v15: probe v10's BC recipe on the wide demos plus 100 `forest` flights, then the
shipped policy's DAgger round 1 from it. The `toolkit` calls are recorded, not run."""

import json

from experiments import probe_v15
from tests.experiments.test_probe_v5 import SCALE, _flag
from tests.experiments.test_probe_v13 import _losses, reference_docs, run_recorded
from tests.experiments.test_results import _eval, _flights

FAMILIES = ("columns", "cylinders", "forest")


def test_the_shipped_chain_runs_on_three_families(tmp_path, monkeypatch):
    out, calls, evals = run_recorded(probe_v15, tmp_path, monkeypatch, FAMILIES)
    demos = str(out / "demos-wide-mix-columns-cylinders-forest")
    (merge,) = [c for c in calls if c[0] == "dataset"]
    assert merge == ("dataset", "merge", demos,
                     *(str(out / f"demos-wide-{f}") for f in FAMILIES))  # fmt: skip
    bcs = [c for c in calls if c[0] == "pretrain"]
    # probe v10's recipe, on the three families' flights, BC seeds 0 and 1
    assert [(_flag(bc, "--out"), _flag(bc, "--seed")) for bc in bcs] == [
        (str(out / "bc-wide-forest-s0"), "0"), (str(out / "bc-wide-forest-s1"), "1")]  # fmt: skip
    for bc in bcs:
        assert _flag(bc, "--dataset") == demos
        assert (_flag(bc, "--schedule"), _flag(bc, "--lr")) == ("cosine", "0.0003")
        assert "--augment" not in bc
    daggers = [c for c in calls if c[0] == "dagger"]
    # the shipped policy's round 1 from each BC seed, on probe v11's scenes for that seed:
    # the same family, radius and relabelling expert
    assert [(_flag(d, "--init"), _flag(d, "--out"), _flag(d, "--seed")) for d in daggers] == [
        (str(out / f"bc-wide-forest-s{k}"), str(out / f"dagger-forest-s{k}-r1"), str(k))
        for k in (0, 1)]  # fmt: skip
    for dagger in daggers:
        assert (_flag(dagger, "--dataset"), _flag(dagger, "--family")) == (demos, "cylinders")
        assert (_flag(dagger, "--fallback-step"), _flag(dagger, "--steps")) == ("1.0", "10")
        assert (_flag(dagger, "--expert-margin"), _flag(dagger, "--velocity-gain")) == (
            "0.35", "0.0")  # fmt: skip
    assert evals == [
        ("straight", "straight"),
        ("bc-wide-forest", str(out / "bc-wide-forest-s0")),
        ("dagger-forest-it2", str(out / "dagger-forest-s0-r1")),
        ("bc-wide-forest", str(out / "bc-wide-forest-s1")),
        ("dagger-forest-it2", str(out / "dagger-forest-s1-r1")),
    ]


def test_the_probe_writes_its_table_demos_losses_and_references(tmp_path):
    out = tmp_path / "out"
    for arm, wins in (("straight", 1), ("bc-wide-forest", 3), ("dagger-forest-it2", 4)):
        _eval(out, arm, wins)
    _eval(out, "bc-wide-forest", 1, seed=1)
    for family, frames, crashed in (("columns", 7966, 0), ("cylinders", 7837, 0),
                                    ("forest", 8100, 2)):  # fmt: skip
        where = out / f"demos-wide-{family}"
        where.mkdir(parents=True)
        outcomes = {"success": 100, "crash": crashed}
        summary = {"episodes": 100, "frames": frames, "attempts": 100 + crashed,
                   "outcomes": outcomes}  # fmt: skip
        (where / "collect.json").write_text(json.dumps({"complete": summary}))
    _losses(out / "bc-wide-forest-s0", {100: 0.02, 3000: 0.0051, 6000: 0.0055})
    _flights(out / "dagger-forest-s0-r1", (0.75, 0.5))
    _flights(out / "dagger-forest-s1-r1", (0.5, 0.25))
    v11 = {"by_seed": {"dagger-wide-it2": {"0": 0.77, "1": 0.7}},
           "learner_success": {"0": {"1": [0.83, 0.54]}, "1": {"1": [0.77, 0.57]}}}  # fmt: skip
    docs = reference_docs(tmp_path, probe_v11=v11)
    text = probe_v15.write_probe(out, docs, SCALE).read_text()
    table = {line.split(" | ")[0][2:]: line for line in text.splitlines() if line[:2] == "| "}
    assert table["bc-wide-forest"].endswith("| 50% |")  # seeds 0 and 1 pooled
    assert table["dagger-forest-it2"].endswith("| 100% |")
    assert table["shipped (v12)"].endswith("| 60% |")
    assert "and 100 `forest` flights" in text
    assert "- bc-wide-forest: seed 0 75% (69%), seed 1 25% (62%); brackets: probe v10's " in text
    assert "- dagger-forest-it2: seed 0 100% (77%); brackets: probe v11's round 1" in text
    assert "- forest: 100 flights, 8100 frames, 2 of 102 attempts crashed" in text
    assert "- cylinders: 100 flights, 7837 frames, 0 of 100 attempts crashed" in text
    assert "- bc-wide-forest (seed 0): best 0.0051 at step 3000 (training loss 0.0005" in text
    assert "bc-wide-forest (seed 1)" not in text  # no metrics: not written
    assert "- bc-taut-wide (seed 0): last 0.0064 at step 6000 (training loss 0.0021)" in text
    assert "per iteration on new training scenes, seed 0: 75%, 50% (the shipped policy's " \
        "round 1: 83%, 54%)" in text  # fmt: skip
    assert "scenes, seed 1: 50%, 25% (probe v11's seed-1 round 1: 77%, 57%)" in text
    data = json.loads((docs / "probe_v15.json").read_text())
    assert data["demos"]["forest"]["frames"] == 8100
    assert data["heldout_by_seed"] == {"bc-wide-forest": {"0": 0.75, "1": 0.25},
                                       "dagger-forest-it2": {"0": 1.0}}  # fmt: skip
    assert data["losses"]["bc-wide-forest"]["0"]["best_step"] == 3000
