"""Probe v25: the shipped recipe, flags unchanged, trained channels-last. The `toolkit`
calls are recorded, not run."""

import json

from experiments import probe_v18, probe_v25
from tests.experiments.test_probe_v5 import SCALE, _flag
from tests.experiments.test_probe_v13 import _losses, reference_docs, run_recorded
from tests.experiments.test_results import _eval, _flights


def test_the_shipped_chain_runs_with_its_own_flags_round_before_bc(tmp_path, monkeypatch):
    out, calls, evals = run_recorded(probe_v25, tmp_path, monkeypatch, runner=probe_v18)
    chain = [c for c in calls if c[0] in ("pretrain", "dagger")]
    assert [(c[0], _flag(c, "--out")) for c in chain] == [
        ("pretrain", str(out / "bc-v25-s0")),
        ("dagger", str(out / "dagger-v25-s0-r1")),
    ]
    bc, dagger = chain
    assert (_flag(bc, "--dataset"), _flag(bc, "--seed")) == (str(out / "demos-wide"), "0")
    assert (_flag(bc, "--schedule"), _flag(bc, "--lr")) == ("cosine", "0.0003")
    for flag in ("--modes", "--no-gru", "--augment", "--dodge-weight", "--depth-aux"):
        assert flag not in bc  # the shipped flags: only the code changed
    assert (_flag(dagger, "--init"), _flag(dagger, "--family")) == (
        str(out / "bc-v25-s0"), "cylinders")  # fmt: skip
    assert (_flag(dagger, "--expert-margin"), _flag(dagger, "--velocity-gain")) == ("0.35", "0.0")
    assert evals == [
        ("straight", "straight"),
        ("dagger-v25-it2", str(out / "dagger-v25-s0-r1")),
        ("bc-v25", str(out / "bc-v25-s0")),
    ]


def _docs(tmp_path, round_wins):
    out = tmp_path / "out"
    for arm, wins in (("straight", 1), ("bc-v25", 2), ("dagger-v25-it2", round_wins)):
        _eval(out, arm, wins)
    _losses(out / "bc-v25-s0", {100: 0.02, 3000: 0.0049, 6000: 0.0052})
    _flights(out / "dagger-v25-s0-r1", (0.75, 0.5))
    v11 = {"by_seed": {"dagger-wide-it2": {"0": 0.77}},
           "learner_success": {"0": {"1": [0.83, 0.54]}}}  # fmt: skip
    docs = reference_docs(tmp_path, probe_v11=v11)
    return probe_v25.write_probe(out, docs, SCALE).read_text(), docs


def test_the_probe_writes_its_table_verdict_and_references(tmp_path):
    text, docs = _docs(tmp_path, 4)
    table = {line.split(" | ")[0][2:]: line for line in text.splitlines() if line[:2] == "| "}
    assert table["bc-v25"].endswith("| 50% |") and table["dagger-v25-it2"].endswith("| 100% |")
    assert "- dagger-v25-it2: seed 0 100% (77%); brackets: probe v11's round 1" in text
    assert "is 100% on its worst seed against the 69% set before the run: the recipe holds" in text
    assert "- bc-v25 (seed 0): best 0.0049 at step 3000 (training loss 0.0005" in text
    assert "seed 0: 75%, 50% (the shipped policy's round 1: 83%, 54%)" in text
    data = json.loads((docs / "probe_v25.json").read_text())
    assert data["heldout_by_seed"]["dagger-v25-it2"] == {"0": 1.0} and data["holds_at"] == 0.69


def test_a_round_below_the_bar_is_reported_as_not_holding(tmp_path):
    text, _ = _docs(tmp_path, 2)  # 50% held-out
    assert (
        "is 50% on its worst seed against the 69% set before the run: the recipe does not " in text
    )
