"""Probe v34: the shipped BC recipe on four times the demos at four times the steps. The
`toolkit` calls are recorded, not run."""

import json

from experiments import probe_v34, study
from experiments.study import Scale
from tests.experiments.test_probe_v5 import SCALE, _flag
from tests.experiments.test_probe_v13 import _losses, reference_docs
from tests.experiments.test_results import _eval


def test_four_collect_seeds_per_family_feed_one_bc_at_four_times_the_steps(tmp_path, monkeypatch):
    calls, evals = [], []
    monkeypatch.setattr(study, "toolkit", lambda out, *args: calls.append(args))
    monkeypatch.setattr(probe_v34, "evaluate", lambda out, arm, seed, policy, *a: evals.append(
        (arm, policy)))  # fmt: skip
    out = tmp_path / "out"
    probe_v34.run_probe(out, SCALE, workers=1)
    collects = [c for c in calls if c[0] == "collect"]
    flown = [(_flag(c, "--family"), _flag(c, "--seed"), _flag(c, "--out")) for c in collects]
    # seed 0 is the shipped demos; seeds 1-3 fly new scenes of the same families
    assert flown == [
        (f, str(k), str(out / (f"demos-wide-{f}" + (f"-seed{k}" if k else ""))))
        for f in ("columns", "cylinders")
        for k in range(4)
    ]
    assert {_flag(c, "--expert-margin") for c in collects} == {"0.35"}
    assert {_flag(c, "--velocity-gain") for c in collects} == {"0.0"}
    (merge,) = [c for c in calls if c[0] == "dataset"]
    assert merge[2] == str(out / "demos-wide-x4") and len(merge) == 3 + 8
    (bc,) = [c for c in calls if c[0] == "pretrain"]
    assert _flag(bc, "--dataset") == str(out / "demos-wide-x4")
    assert (_flag(bc, "--steps"), _flag(bc, "--schedule"), _flag(bc, "--lr")) == (
        "24000",
        "cosine",
        "0.0003",
    )
    assert evals == [("straight", "straight"), ("bc-wide-x4", str(out / "bc-wide-x4-s0"))]


def test_the_smoke_scale_keeps_its_own_steps():
    assert probe_v34.steps(Scale()) == 24000
    assert probe_v34.steps(Scale(bc_steps=20)) == 20


def test_the_probe_judges_its_bc_by_the_rule_set_before_the_run(tmp_path):
    out = tmp_path / "out"
    _eval(out, "straight", 1)
    _eval(out, "bc-wide-x4", 3)  # 3 of 4 flights per row: 75%, the rule's line
    _losses(out / "bc-wide-x4-s0", {100: 0.02, 12000: 0.0050, 24000: 0.0053})
    forest = {"bc-wide-forest": {"0": 0.72, "1": 0.71}}
    docs = reference_docs(tmp_path, probe_v15={"heldout_by_seed": forest})
    text = probe_v34.write_probe(out, docs, SCALE).read_text()
    table = {line.split(" | ")[0][2:]: line for line in text.splitlines() if line[:2] == "| "}
    assert table["bc-wide-x4"].endswith("| 75% |")
    assert "`bc-wide-x4` seed 0: 75% held-out; it passes the 75% set before the run." in text
    assert "best 0.0050 at step 12000" in text
    assert "- `bc-taut-wide` (probe v10, 200 flights, 6000 steps): seed 0 69%, seed 1 62%" in text
    assert "- `bc-wide-forest` (probe v15, 300 flights, 6000 steps): seed 0 72%, seed 1 71%" in text
    # study v5's committed records are the same-scene references
    assert "- study v5 `bc` (200 flights, 6000 steps): seed 0 55%, seed 1 62%, seed 2 52%" in text
    data = json.loads((docs / "probe_v34.json").read_text())
    assert data["heldout"] == 0.75 and data["rule"] == 0.75
    _eval(out, "bc-wide-x4", 2, seed=1)  # a second seed does not change seed 0's verdict
    assert "seed 0: 75% held-out; it passes" in probe_v34.write_probe(out, docs, SCALE).read_text()
