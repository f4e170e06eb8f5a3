"""Probe v29: probe v28's fine-tune four times as long with the anchor ten times looser,
as arm long-ours in probe v28's directory. Fine-tunes and evaluations are recorded."""

import json

from experiments import probe_v28, probe_v29, study
from tests.experiments.test_probe_v5 import SCALE
from tests.experiments.test_probe_v19 import _eval, v19_docs
from tests.experiments.test_probe_v28 import _curve


def test_it_runs_probe_v28_longer_and_looser_under_its_own_names(tmp_path, monkeypatch):
    calls = []
    monkeypatch.setattr(probe_v28.probe_v13, "wide_demos", lambda out, s, w: tmp_path / "demos")
    monkeypatch.setattr(
        probe_v28, "fine_tune", lambda out, start, data, s, seed, prefix: calls.append(
            (start, seed, prefix, s.finetune_env_steps, s.finetune_anchor_weight,
             s.finetune_eval_every)) or out / f"{prefix}ours-s{seed}"
    )  # fmt: skip
    monkeypatch.setattr(
        probe_v28, "evaluate", lambda out, arm, seed, policy, suites, s, w: calls.append(
            (arm, seed, policy, s.eval_episodes))
    )  # fmt: skip
    probe_v29.run_probe(tmp_path, SCALE, 1, (0,))
    steps, anchor, every = (SCALE.finetune_env_steps, SCALE.finetune_anchor_weight,
                            SCALE.finetune_eval_every)  # fmt: skip
    assert calls == [
        (study.SHIPPED, 0, "long-", 4 * steps, anchor / 10, 2 * every),
        ("long-ours", 0, str(tmp_path / "long-ours-s0"), 60),
    ]


def test_its_docs_read_only_its_own_runs(tmp_path):
    out = tmp_path / "out"
    _eval(out, "ours", 14, 30)  # probe v28's seed 0, in the same directory
    _curve(out, 0, [0.8, 0.8])
    _eval(out, "long-ours", 16, 36)  # 90% fresh
    run = out / "long-ours-s0"
    run.mkdir()
    rows = [{"step": 2000 * k, "eval_success": v} for k, v in enumerate([0.8, 0.7, 0.85])]
    (run / "metrics.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows))
    docs = v19_docs(tmp_path)
    text = probe_v29.write_probe(out, docs, SCALE).read_text()
    assert text.startswith("# Probe v29: a longer, looser `ours` step from the shipped policy")
    names = {line.split(" | ")[0][2:] for line in text.splitlines() if line[:2] == "| "}
    arms = ("straight", "shipped", "long-ours-s0", "long-ours")
    assert names == {"arm"} | {f"{a} ({p})" for p in ("seen", "fresh") for a in arms}
    assert "Fresh held-out mean of rows: 90% pooled (long-ours-s0 90%)" in text
    assert "- long-ours-s0: 0: 80%, 2000: 70%, 4000: 85%; largest dip 10 points" in text
    assert f"for {4 * SCALE.finetune_env_steps} env steps" in text
    data = json.loads((docs / "probe_v29.json").read_text())
    assert data["verdict"] == {"keeps": "met", "dip": "missed", "replaces": "long-ours-s0"}
    assert (docs / "figures" / "probe_v29_finetune.png").exists()
