"""Probe v10: probe v9's velocity-free BC recipe on four times the training flights, and
on labels from an expert with a wider margin. The `toolkit` calls are recorded, not run."""

import json

from experiments import probe_v10, study
from tests.experiments.test_probe_v5 import SCALE, _flag
from tests.experiments.test_results import _eval


def test_the_arms_change_the_data_or_the_margin_only(tmp_path, monkeypatch):
    calls, evals = [], []
    monkeypatch.setattr(study, "toolkit", lambda out, *args: calls.append(args))
    margins = []

    def evaluate(out, arm, seed, policy, suites, s, workers):
        evals.append((arm, policy))
        margins.append(s.expert_margin)

    monkeypatch.setattr(probe_v10, "evaluate", evaluate)
    probe_v10.run_probe(tmp_path, SCALE, workers=1)
    collects = [c for c in calls if c[0] == "collect"]
    assert {_flag(c, "--velocity-gain") for c in collects} == {"0.0"}
    assert {_flag(c, "--episodes") for c in collects} == {str(SCALE.demos_per_family)}
    default = {
        (_flag(c, "--family"), _flag(c, "--seed")) for c in collects if "--expert-margin" not in c
    }
    assert default == {(f, str(k)) for f in ("columns", "cylinders") for k in range(4)}
    wide = [c for c in collects if "--expert-margin" in c]
    assert {
        (_flag(c, "--family"), _flag(c, "--seed"), _flag(c, "--expert-margin")) for c in wide
    } == {
        ("columns", "0", "0.35"),
        ("cylinders", "0", "0.35"),
    }
    # Seed 0's default collections are probe v9's (the same names and flags), so the data
    # grows; the wide ones fly the same scenes under their own names.
    outs = {_flag(c, "--out") for c in collects}
    assert {str(tmp_path / "demos-free-columns"), str(tmp_path / "demos-wide-columns")} <= outs
    merges = {c[2]: c[3:] for c in calls if c[:2] == ("dataset", "merge")}
    assert len(merges[str(tmp_path / "demos-free-x4")]) == 8
    assert len(merges[str(tmp_path / "demos-wide")]) == 2
    pretrains = {_flag(c, "--out"): c for c in calls if c[0] == "pretrain"}
    want = {"bc-taut-x4": ("6000", "demos-free-x4"), "bc-taut-wide": ("6000", "demos-wide")}
    for arm, (steps, data) in want.items():
        c = pretrains[str(tmp_path / f"{arm}-s0")]
        assert (_flag(c, "--steps"), _flag(c, "--dataset")) == (steps, str(tmp_path / data))
        assert _flag(c, "--schedule") == "cosine" and _flag(c, "--lr") == str(SCALE.bc_lr)
    assert evals == [
        ("straight", "straight"),
        ("expert", "expert"),
        ("bc-taut-x4", str(tmp_path / "bc-taut-x4-s0")),
        ("bc-taut-wide", str(tmp_path / "bc-taut-wide-s0")),
        ("expert-wide", "expert"),
        ("bc-taut-wide", str(tmp_path / "bc-taut-wide-s1")),
    ]
    assert margins == [0.2, 0.2, 0.2, 0.2, 0.35, 0.2]
    # The second seed trains on the same demos, under its own seed.
    second = pretrains[str(tmp_path / "bc-taut-wide-s1")]
    assert _flag(second, "--seed") == "1"
    assert _flag(second, "--dataset") == str(tmp_path / "demos-wide")
    assert {_flag(c, "--seed") for o, c in pretrains.items() if not o.endswith("-s1")} == {"0"}


def test_the_probe_writes_probe_v9s_row_and_losses_beside_its_own(tmp_path):
    for arm, wins in (("straight", 1), ("expert", 4), ("bc-taut-x4", 3)):
        _eval(tmp_path, arm, wins)
    _eval(tmp_path, "bc-taut-wide", 2)
    _eval(tmp_path, "bc-taut-wide", 4, seed=1)
    data = tmp_path / "demos-free-x4" / "meta"
    data.mkdir(parents=True)
    (data / "info.json").write_text(json.dumps({"total_frames": 61234}))
    for part, crashes in (("columns", 3), ("cylinders-seed1", 1)):
        (tmp_path / f"demos-free-{part}").mkdir()
        outcomes = {"success": 100, "crash": crashes}
        (tmp_path / f"demos-free-{part}" / "collect.json").write_text(
            json.dumps({"complete": {"outcomes": outcomes}})
        )
    run = tmp_path / "bc-taut-x4-s0"
    run.mkdir()
    row = {"step": 6000, "train_loss": 0.002, "val_loss": 0.004}
    (run / "metrics.jsonl").write_text(json.dumps({"step": 10}) + "\n" + json.dumps(row) + "\n")
    docs = tmp_path / "docs"
    docs.mkdir()
    rows = {"heldout/boxes": {"episodes": 20, "success_rate": 0.5, "success_ci": [0.3, 0.7]}}
    loss = {"step": 6000, "train_loss": 0.0031, "val_loss": 0.0044}
    v9 = {"arms": {"bc-taut-long": {"rows": rows}}, "losses": {"bc-taut-long": loss}}
    (docs / "probe_v9.json").write_text(json.dumps(v9))
    text = probe_v10.write_probe(tmp_path, docs, SCALE).read_text()
    rates = [line for line in text.splitlines() if line[:2] == "| " and "%" in line]
    table = {line.split(" | ")[0][2:]: line for line in rates}
    assert {"straight", "expert", "bc-taut-x4", "bc-taut-long (v9)"} <= set(table)
    assert "expert-wide" not in table  # not run yet
    assert table["bc-taut-wide"].endswith("| 75% |")  # its two seeds pooled
    assert "BC seed by seed: seed 0 50%, seed 1 100%" in text
    assert table["bc-taut-x4"].endswith("| 75% |")
    # boxes: probe v9's 50% beats this run's straight line (1 of 4).
    assert "**50% [30, 70]**" in table["bc-taut-long (v9)"]
    assert "| bc-taut-x4 | 800 | 61234 | 0.2 | 6000 | 4 of 204 |" in text
    assert "| bc-taut-wide | 200 | ? | 0.35 | 6000 | ? |" in text
    assert "- bc-taut-x4: step 6000, 0.0020, 0.0040 (0.0031, 0.0044)" in text
    written = json.loads((docs / "probe_v10.json").read_text())
    assert written["frames"]["bc-taut-x4"] == 61234 and set(written["losses"]) == {"bc-taut-x4"}
    assert written["arms"]["bc-taut-x4"]["rows"]["heldout/boxes"]["success_rate"] == 0.75


def test_full_scale_wide_bc_runs_6000_steps():
    """The recipe probes v14-v16 change one thing of."""
    assert probe_v10.wide_steps(SCALE) == 6000
    assert probe_v10.wide_steps(study.SCALES["smoke"]) == study.SCALES["smoke"].bc_steps
