"""Probe v18: probe v10's BC recipe and the shipped policy's DAgger round 1 with
`--no-gru`. The `toolkit` calls are recorded, not run."""

import json

import numpy as np

from experiments import probe_v18
from tests.experiments.test_probe_v5 import SCALE, _flag
from tests.experiments.test_probe_v13 import _losses, reference_docs, run_recorded
from tests.experiments.test_results import _eval, _flights


def test_the_shipped_chain_runs_without_the_gru_round_before_bc_evals(tmp_path, monkeypatch):
    out, calls, evals = run_recorded(probe_v18, tmp_path, monkeypatch)
    demos = str(out / "demos-wide")
    chain = [c for c in calls if c[0] in ("pretrain", "dagger")]
    # each seed's BC, then its round from it, before the next seed trains
    assert [(c[0], _flag(c, "--out")) for c in chain] == [
        ("pretrain", str(out / "bc-nogru-s0")), ("dagger", str(out / "dagger-nogru-s0-r1")),
        ("pretrain", str(out / "bc-nogru-s1")), ("dagger", str(out / "dagger-nogru-s1-r1")),
    ]  # fmt: skip
    for bc, seed in zip(chain[::2], ("0", "1"), strict=True):
        # probe v10's recipe on its demos, the one change being --no-gru
        assert (_flag(bc, "--dataset"), _flag(bc, "--seed")) == (demos, seed)
        assert (_flag(bc, "--schedule"), _flag(bc, "--lr")) == ("cosine", "0.0003")
        assert "--no-gru" in bc and "--augment" not in bc
    for dagger, seed in zip(chain[1::2], ("0", "1"), strict=True):
        # the shipped policy's round 1 on probe v11's scenes for that seed
        assert _flag(dagger, "--init") == str(out / f"bc-nogru-s{seed}")
        assert (_flag(dagger, "--seed"), _flag(dagger, "--family")) == (seed, "cylinders")
        assert (_flag(dagger, "--fallback-step"), _flag(dagger, "--steps")) == ("1.0", "10")
        assert (_flag(dagger, "--expert-margin"), _flag(dagger, "--velocity-gain")) == (
            "0.35", "0.0")  # fmt: skip
    # the deciding arm on both seeds first, the BCs last
    assert evals == [
        ("straight", "straight"),
        ("dagger-nogru-it2", str(out / "dagger-nogru-s0-r1")),
        ("dagger-nogru-it2", str(out / "dagger-nogru-s1-r1")),
        ("bc-nogru", str(out / "bc-nogru-s0")),
        ("bc-nogru", str(out / "bc-nogru-s1")),
    ]


def test_the_probe_writes_its_table_seeds_losses_and_references(tmp_path):
    out = tmp_path / "out"
    for arm, wins in (("straight", 1), ("bc-nogru", 2), ("dagger-nogru-it2", 4)):
        _eval(out, arm, wins)
    _eval(out, "dagger-nogru-it2", 2, seed=1)
    _losses(out / "bc-nogru-s0", {100: 0.02, 3000: 0.0049, 6000: 0.0052})
    _flights(out / "dagger-nogru-s0-r1", (0.75, 0.5))
    v11 = {"by_seed": {"dagger-wide-it2": {"0": 0.77, "1": 0.7}},
           "learner_success": {"0": {"1": [0.83, 0.54]}, "1": {"1": [0.77, 0.57]}}}  # fmt: skip
    docs = reference_docs(tmp_path, probe_v11=v11)
    text = probe_v18.write_probe(out, docs, SCALE).read_text()
    table = {line.split(" | ")[0][2:]: line for line in text.splitlines() if line[:2] == "| "}
    assert table["bc-nogru"].endswith("| 50% |")
    assert table["dagger-nogru-it2"].endswith("| 75% |")  # seeds 0 and 1 pooled
    assert table["shipped (v12)"].endswith("| 60% |")
    assert "with `--no-gru`: the 4 frames enter the CNN as channels" in text
    assert "- bc-nogru: seed 0 50% (69%); brackets: probe v10's `bc-taut-wide`" in text
    assert "- dagger-nogru-it2: seed 0 100% (77%), seed 1 50% (70%); brackets: " in text
    assert "- bc-nogru (seed 0): best 0.0049 at step 3000 (training loss 0.0005" in text
    assert "bc-nogru (seed 1)" not in text  # no metrics: not written
    assert "with the GRU (seed 0): last 0.0064 at step 6000 (training loss 0.0021)" in text
    assert "seed 0: 75%, 50% (the shipped policy's round 1: 83%, 54%)" in text
    assert "seed 1:" not in text  # its round's flights are not there
    data = json.loads((docs / "probe_v18.json").read_text())
    assert data["heldout_by_seed"] == {"bc-nogru": {"0": 0.5},
                                       "dagger-nogru-it2": {"0": 1.0, "1": 0.5}}  # fmt: skip
    assert data["losses"]["bc-nogru"]["0"]["best_step"] == 3000
    assert "flew past the goal" not in text  # no far-end exits recorded
    assert data["far_end_misses"] == {"bc-nogru": [], "dagger-nogru-it2": []}


def test_miss_lines_give_the_median_distance_and_the_sides():
    misses = {"a": np.array([[1.2, 0.0], [1.5, 0.4], [-0.9, -0.6]]), "b": np.zeros((0, 2))}
    (line,) = [x for x in probe_v18.miss_lines(misses) if x.startswith("- ")]
    assert line == (
        "- a: 3 passed the goal a median 1.20 m from its centre at their closest "
        "(the goal's radius: 1 m), 2 of them to its +y side, 1 to its -y side"
    )
    assert probe_v18.miss_lines({"b": np.zeros((0, 2))}) == []
