"""Probe v26: the shipped recipe with BC and DAgger's retraining on mirrored samples. The
`toolkit` calls are recorded, not run."""

import json

from experiments import probe_v18, probe_v26
from tests.experiments.test_probe_v5 import SCALE, _flag
from tests.experiments.test_probe_v13 import _losses, reference_docs, run_recorded
from tests.experiments.test_results import _eval, _flights


def test_bc_and_the_round_both_mirror_round_before_bc(tmp_path, monkeypatch):
    out, calls, evals = run_recorded(probe_v26, tmp_path, monkeypatch, runner=probe_v18)
    chain = [c for c in calls if c[0] in ("pretrain", "dagger")]
    assert [(c[0], _flag(c, "--out")) for c in chain] == [
        ("pretrain", str(out / "bc-mirror-s0")),
        ("dagger", str(out / "dagger-mirror-s0-r1")),
    ]
    bc, dagger = chain
    assert "--mirror" in bc and "--mirror" in dagger
    assert (_flag(bc, "--schedule"), _flag(bc, "--lr")) == ("cosine", "0.0003")
    for flag in ("--modes", "--no-gru", "--augment", "--dodge-weight", "--depth-aux"):
        assert flag not in bc and flag not in dagger  # mirroring is the one change
    assert _flag(dagger, "--init") == str(out / "bc-mirror-s0")
    assert (_flag(dagger, "--expert-margin"), _flag(dagger, "--family")) == ("0.35", "cylinders")
    assert evals == [
        ("straight", "straight"),
        ("dagger-mirror-it2", str(out / "dagger-mirror-s0-r1")),
        ("bc-mirror", str(out / "bc-mirror-s0")),
    ]


def test_the_verdict_follows_the_rule_set_before_the_run():
    assert probe_v26.verdict({}) == "undecided: seed 0 has not run"
    assert probe_v26.verdict({"0": 0.82}) == "a lift"
    assert probe_v26.verdict({"0": 0.85, "1": 0.68}) == "a loss"
    assert probe_v26.verdict({"0": 0.81, "1": 0.9}) == "no detectable change"
    assert probe_v26.verdict({"0": 0.6}) == "a loss"


def test_the_probe_writes_its_table_verdict_and_references(tmp_path):
    out = tmp_path / "out"
    for arm, wins in (("straight", 1), ("bc-mirror", 2), ("dagger-mirror-it2", 4)):
        _eval(out, arm, wins)
    _losses(out / "bc-mirror-s0", {100: 0.02, 3000: 0.0049, 6000: 0.0052})
    _flights(out / "dagger-mirror-s0-r1", (0.75, 0.5))
    v11 = {"by_seed": {"dagger-wide-it2": {"0": 0.77}},
           "learner_success": {"0": {"1": [0.83, 0.54]}}}  # fmt: skip
    v25 = {"heldout_by_seed": {"bc-v25": {"0": 0.67}, "dagger-v25-it2": {"0": 0.74, "1": 0.73}}}
    docs = reference_docs(tmp_path, probe_v11=v11, probe_v25=v25)
    text = probe_v26.write_probe(out, docs, SCALE).read_text()
    table = {line.split(" | ")[0][2:]: line for line in text.splitlines() if line[:2] == "| "}
    assert table["bc-mirror"].endswith("| 50% |")
    assert table["dagger-mirror-it2"].endswith("| 100% |")
    assert "unmirrored and channels-last: BC seed 0 67%; round 1 seed 0 74%, seed 1 73%." in text
    assert "is 100% on seed 0 (a lift needs 82%) and 100% on its worst seed" in text
    assert text.count(": a lift.") == 1
    data = json.loads((docs / "probe_v26.json").read_text())
    assert data["verdict"] == "a lift" and data["lifts_at"] == 0.82
    assert data["heldout_by_seed"]["dagger-mirror-it2"] == {"0": 1.0}
