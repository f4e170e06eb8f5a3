"""Probe v32: the shipped recipe, mirrored, on seed 2. The `toolkit` calls and evaluations
are recorded, not run."""

import json

import pytest

from experiments import probe_v28, probe_v32, study
from tests.experiments.test_probe_v5 import SCALE, _flag
from tests.experiments.test_probe_v19 import _eval, v19_docs
from tests.experiments.test_probe_v31 import record_recipe


def test_it_runs_the_shipped_recipe_mirrored_on_seed_2(tmp_path, monkeypatch):
    calls, evals = record_recipe(monkeypatch)
    out = tmp_path / "out"
    probe_v32.run_probe(out, SCALE, workers=1)
    collects = [c for c in calls if c[0] == "collect"]
    assert {(_flag(c, "--seed"), _flag(c, "--expert-margin")) for c in collects} == {("0", "0.35")}
    ((bc,), (dagger,)) = ([c for c in calls if c[0] == k] for k in ("pretrain", "dagger"))
    assert "--mirror" in bc and "--mirror" in dagger  # BC and DAgger's retraining
    for flag in ("--modes", "--no-gru", "--augment", "--dodge-weight"):
        assert flag not in bc and flag not in dagger
    assert (_flag(bc, "--out"), _flag(bc, "--seed"), _flag(bc, "--steps")) == (
        str(out / "bc-v32-s2"), "2", "6000")  # fmt: skip
    assert (_flag(dagger, "--init"), _flag(dagger, "--seed")) == (str(out / "bc-v32-s2"), "2")
    assert (_flag(dagger, "--iterations"), _flag(dagger, "--expert-margin")) == ("2", "0.35")
    assert evals == [
        ("dagger-v32-it2", 2, str(out / "dagger-v32-s2-r1"), study.SUITES, 60),
        ("bc-v32", 2, str(out / "bc-v32-s2"), study.SUITES, 20),
    ]


def v31_docs(tmp_path):
    """docs/ with probe v19's arms, probe v31's seed 2 (seen 70%, fresh 77.5%: 75% on all
    60) and BC (50%), and the earlier seeds' means."""
    docs = v19_docs(tmp_path)
    v31 = tmp_path / "v31"
    _eval(v31, "dagger-v31-it2", 14, 31, seed=2)
    arms = {k: p for k, p in probe_v28.split(v31, SCALE, "dagger-v31-it2").items() if "-s2" in k}
    records = {
        "probe_v31": {"arms": arms, "bc_heldout": {"bc-v31-s2 (seen)": 0.5},
                      "heldout": {"dagger-v31-it2-s2 (seen)": 0.70}},
        "probe_v25": {"heldout_by_seed": {"dagger-v25-it2": {"0": 0.74, "1": 0.73}}},
        "probe_v26": {"heldout_by_seed": {"dagger-mirror-it2": {"0": 0.68, "1": 0.83},
                                          "bc-mirror": {"0": 0.65, "1": 0.79}}},
    }  # fmt: skip
    for name, record in records.items():
        (docs / f"{name}.json").write_text(json.dumps(record))
    return docs


def _fly_moved_start(out, arm, seed):
    """Every moved-start episode of `arm`'s evaluation succeeds."""
    path = out / "eval" / f"{arm}-{seed}" / "moved-start" / "results.json"
    eps = json.loads(path.read_text())["episodes"]
    path.write_text(json.dumps({"episodes": [e | {"success": True, "collision": False}
                                             for e in eps]}))  # fmt: skip


@pytest.mark.parametrize(
    ("seen", "fresh", "moved", "lift", "replaces"),
    [(16, 34, True, True, True), (16, 34, False, False, False), (14, 30, True, False, False),
     (18, 32, True, True, False)],
)  # fmt: skip
def test_the_probe_sets_seed_2_mirrored_beside_unmirrored(
    tmp_path, seen, fresh, moved, lift, replaces
):
    out = tmp_path / "out"
    _eval(out, "dagger-v32-it2", seen, fresh, seed=2)
    if moved:
        _fly_moved_start(out, "dagger-v32-it2", 2)
    _eval(out, "bc-v32", 12, 0, seed=2)  # seen 60%
    (out / "compute.jsonl").write_text(json.dumps({"command": "dagger", "seconds": 300}))
    retrain = out / "dagger-v32-s2-r1" / "iter-1" / "policy"
    retrain.mkdir(parents=True)
    (retrain / "metrics.jsonl").write_text(json.dumps({"step": 100, "precision": "bf16"}) + "\n")
    docs = v31_docs(tmp_path)
    text = probe_v32.write_probe(out, docs, SCALE).read_text()
    assert "DAgger's retraining here ran in bf16 (`--precision auto`" in text
    names = [line.split(" | ")[0][2:] for line in text.splitlines() if line[:2] == "| "]
    assert [n for n in names if n != "arm"] == [
        "straight (seen)", "shipped (seen)", "dagger-v31-it2-s2 (seen)", "dagger-v32-it2-s2 (seen)",
        "straight (fresh)", "shipped (fresh)", "dagger-v31-it2-s2 (fresh)",
        "dagger-v32-it2-s2 (fresh)"]  # fmt: skip
    mine = f"{seen / 20:.0%}"
    assert "- unmirrored: seed 0 74%, seed 1 73%, seed 2 70%; mean 72%" in text
    assert f"- mirrored: seed 0 68%, seed 1 83%, seed 2 {mine}" in text
    assert (
        "BC alone (`bc-v32-s2`, the seen scenes): held-out 60% (unmirrored, probe v31: 50%)."
        in text
    )
    every = f"{(seen + fresh) / 60:.0%}"
    rest = "100%" if moved else every
    assert f"flies {every} held-out and {rest} moved-start (unmirrored: 75% and 75%)" in text
    assert ("mirroring is a lift on this seed." in text) == lift
    assert ("it would replace it." in text) == replaces
    verdict = json.loads((docs / "probe_v32.json").read_text())["verdict"]["dagger-v32-it2-s2"]
    assert (verdict["lift"], verdict["replaces"]) == (lift, replaces)
    assert verdict["all_heldout"] == pytest.approx((seen + fresh) / 60)
    assert "Wall-clock minutes on 2 cores: dagger 5.0; 5 in all." in text
