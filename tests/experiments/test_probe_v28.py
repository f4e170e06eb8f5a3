"""Probe v28: the study's `ours` step from the shipped policy on two DDPG seeds, each run
flying 60 scenes per row, read as 20 seen and 40 fresh beside probe v19's arms.
Fine-tunes and evaluations are recorded, not run."""

import json

import pytest

from experiments import probe_v28, study
from tests.experiments.test_probe_v5 import SCALE
from tests.experiments.test_probe_v19 import _eval, v19_docs


def test_each_seed_fine_tunes_the_shipped_policy_and_flies_60_scenes(tmp_path, monkeypatch):
    calls = []
    demos = tmp_path / "demos-wide"
    monkeypatch.setattr(probe_v28.probe_v13, "wide_demos", lambda out, s, w: demos)
    monkeypatch.setattr(
        probe_v28, "fine_tune", lambda out, start, data, s, seed, prefix: calls.append(
            ("fine_tune", start, data, seed)) or out / f"ours-s{seed}"
    )  # fmt: skip
    monkeypatch.setattr(
        probe_v28, "evaluate", lambda out, arm, seed, policy, suites, s, w: calls.append(
            (arm, seed, policy, suites, s.eval_episodes))
    )  # fmt: skip
    probe_v28.run_probe(tmp_path, SCALE, 1)
    assert calls == [
        ("fine_tune", study.SHIPPED, demos, 0),
        ("ours", 0, str(tmp_path / "ours-s0"), study.SUITES, 60),
        ("fine_tune", study.SHIPPED, demos, 1),
        ("ours", 1, str(tmp_path / "ours-s1"), study.SUITES, 60),
    ]


def _curve(out, seed, successes):
    run = out / f"ours-s{seed}"
    run.mkdir(parents=True)
    rows = [{"step": 1000 * k, "eval_success": v} for k, v in enumerate(successes)]
    (run / "metrics.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows))


@pytest.mark.parametrize(
    ("fresh", "low", "keeps", "dip", "ships"),
    [
        ((36, 28), 0.70, "met", "met", "ours-s0"),  # 90% and 70%: pooled 80%
        ((30, 28), 0.60, "missed", "missed", "none"),  # 75% and 70%: pooled 72%
    ],
)
def test_the_probe_pools_the_seeds_and_applies_the_rules(tmp_path, fresh, low, keeps, dip, ships):
    out = tmp_path / "out"
    for seed, wins in enumerate(fresh):
        _eval(out, "ours", 14, wins, seed=seed)  # seen 70%
    _curve(out, 0, [0.75, low, 0.80, 0.75])
    _curve(out, 1, [0.70, 0.70, 0.65, 0.70])
    log = [{"command": c, "out": str(out / o), "seconds": 60} for c, o in (
        ("collect", "demos-wide-columns"), ("warmstart", "warmstart-s0"), ("finetune", "ours-s0"),
        ("eval", "eval/ours-0/train"), ("finetune", "long-ours-s0"),
        ("eval", "eval/long-ours-0/train"))]  # fmt: skip
    (out / "compute.jsonl").write_text("".join(json.dumps(r) + "\n" for r in log))
    docs = v19_docs(tmp_path)
    text = probe_v28.write_probe(out, docs, SCALE).read_text()
    names = [line.split(" | ")[0][2:] for line in text.splitlines() if line[:2] == "| "]
    assert [n for n in names if n != "arm"] == [
        f"{a} ({p})" for p in ("seen", "fresh")
        for a in ("straight", "shipped", "ours-s0", "ours-s1", "ours")]  # fmt: skip
    pooled = (fresh[0] + fresh[1]) / 80
    seed_0 = fresh[0] / 40
    assert f"Fresh held-out mean of rows: {pooled:.0%} pooled (ours-s0 {seed_0:.0%}, " in text
    assert "the shipped policy 75%." in text
    assert f"shipped policy's 76% fresh held-out: {keeps}." in text
    assert f"below its start: {dip}." in text
    assert f"on one seed): {ships}." in text
    assert f"- ours-s0: 0: 75%, 1000: {low:.0%}, 2000: 80%, 3000: 75%; largest dip" in text
    assert (docs / "figures" / "probe_v28_finetune.png").exists()
    data = json.loads((docs / "probe_v28.json").read_text())
    assert data["verdict"] == {"keeps": keeps, "dip": dip, "replaces": ships}
    assert data["heldout"]["ours (fresh)"] == pytest.approx(pooled)
    assert data["dips"]["ours-s0"]["dip"] == pytest.approx(0.75 - low)
    # Probe v29's runs share the directory but not the minutes.
    assert data["minutes"] == {"collect": 1.0, "warmstart": 1.0, "finetune": 1.0, "eval": 1.0}
