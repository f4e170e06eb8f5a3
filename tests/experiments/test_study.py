"""The results study end to end at its smoke scale: every arm evaluated on the same suites,
DAgger rounds chained on the previous round's policy and aggregate, and a rerun that
redoes nothing, on this machine or, from the docs' records, on a fresh one."""

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def _study(out: Path, docs: Path) -> str:
    cmd = [sys.executable, "-m", "experiments.study", "--scale", "smoke"]
    cmd += ["--out", str(out), "--docs", str(docs), "--workers", "1"]
    env = {**os.environ, "MUJOCO_GL": "egl", "HF_HUB_OFFLINE": "1"}
    done = subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True, timeout=2400)
    assert done.returncode == 0, done.stderr[-2000:]
    return done.stdout


def test_smoke_study_chains_rounds_and_resumes(tmp_path):
    out, docs = tmp_path / "out", tmp_path / "docs"
    first = _study(out, docs)
    results = json.loads((docs / "results.json").read_text())
    assert set(results["pooled"]) == {
        "straight",
        "expert",
        "bc",
        "dagger",
        "ours",
        "fenced",
        "shipped",
        "bc-narrow",
        "scratch",
        "nogru",
        "depth",
    }
    for arm, pooled in results["pooled"].items():
        assert len(pooled["rows"]) == 7, arm  # train, five held-out families, moved-start
    assert list(results["dagger_heldout_curve"]) == ["0", "1", "2"]
    r1, r2 = (json.loads((out / f"dagger-s0-r{k}" / "config.json").read_text()) for k in (1, 2))
    assert r1["init"] == str((out / "bc-s0").resolve())
    assert r2["init"] == str((out / "dagger-s0-r1").resolve())
    assert r2["dataset"] == str((out / "dagger-s0-r1" / "iter-1" / "aggregate").resolve())
    assert r1["dagger"]["velocity_gain"] == r2["dagger"]["velocity_gain"] == 0.0
    assert (r1["dagger"]["fallback_step"], r2["dagger"]["fallback_step"]) == (1.0, 2.0)
    for part in ("demos-columns", "demos-cylinders"):
        key = json.loads((out / part / "collect.json").read_text())["config"]
        assert key["velocity_gain"] == 0.0
    fenced = json.loads((out / "fenced-s0" / "config.json").read_text())
    assert (fenced["kind"], fenced["margin"], fenced["rate"]) == ("fenced", 0.5, 1.0)
    assert fenced["sources"] == [str((out / "dagger-s0-r2").resolve())]  # the dagger arm's
    ws = json.loads((out / "warmstart-s0" / "config.json").read_text())
    assert ws["init"] == str((out / "dagger-s0-r2").resolve())  # ours starts from dagger
    ft = json.loads((out / "ours-s0" / "config.json").read_text())["online"]["ddpg"]
    assert (ft["bc_weight"], ft["anchor_weight"]) == (0.4, 10.0)  # held near the dagger policy
    assert len(results["finetune"]["ours-s0"]["curve"]) >= 2  # before any update, and after
    # The widening ablation: the same number of flights, all upright columns, new scenes.
    b = json.loads((out / "demos-columns-seed1" / "collect.json").read_text())["config"]
    assert (b["family"], b["seed"]) == ("columns", 1)
    narrow = json.loads((out / "demos-narrow" / "meta" / "info.json").read_text())
    demos = json.loads((out / "demos" / "meta" / "info.json").read_text())
    assert narrow["total_episodes"] == demos["total_episodes"] == 4
    # The GRU and image ablations: the dagger chain with one thing changed.
    nogru = json.loads((out / "nogru-s0-r2" / "config.json").read_text())
    assert nogru["network"]["use_gru"] is False
    assert nogru["init"] == str((out / "nogru-s0-r1").resolve())
    depth = json.loads((out / "depth-s0-r2" / "config.json").read_text())
    assert depth["image"] == "depth" and depth["network"]["use_gru"] is True
    gray_info = json.loads((out / "demos" / "meta" / "info.json").read_text())
    depth_info = json.loads((out / "demos-depth" / "meta" / "info.json").read_text())
    assert depth_info["total_frames"] == gray_info["total_frames"]  # the same flights
    assert "ablations" in results and set(results["ablations"]) >= {"nogru", "depth"}
    # The fenced arm's own targets, after dagger's and ours's, none of them about `ours`.
    targets = (docs / "results.md").read_text().split("## Targets")[1].split("\n## ")[0]
    dagger, fenced = targets.split("The `fenced` arm:")
    assert "`ours`" in dagger and "`ours`" not in fenced and fenced.count("- ") == 4
    assert "+ eval straight-0 on heldout" in first
    rows = [json.loads(line) for line in (out / "compute.jsonl").read_text().splitlines()]
    assert {"collect", "pretrain", "dagger", "eval"} <= {r["command"] for r in rows}
    again = _study(out, docs)
    assert not [line for line in again.splitlines() if line.startswith("+ ")]  # nothing ran
    assert "= done" not in again  # every unit's evaluations are there: no stage is visited
    assert again.startswith("0 records restored")
    assert json.loads((docs / "results.json").read_text())["pooled"] == results["pooled"]
    # A fresh machine: out/ is gone, the docs' records bring back every finished unit.
    shutil.rmtree(out)
    fresh = _study(out, docs)
    assert not [line for line in fresh.splitlines() if line.startswith("+ ")]  # nothing ran
    assert int(fresh.split(" ", 1)[0]) > 10  # the evaluations, metrics and compute log
    again_results = json.loads((docs / "results.json").read_text())
    for key in ("pooled", "dagger_heldout_curve", "finetune", "ablations"):
        assert again_results[key] == results[key], key


def test_arms_run_on_their_seeds_and_ablations_go_arm_by_arm(tmp_path, monkeypatch):
    """The GRU and image ablations run on the dagger arm's seeds, one arm on every seed
    before the next (a stopped study has whole ablations); bc-narrow and scratch run on
    `ablation_seeds` only. The `toolkit` calls are recorded, not run."""
    from dataclasses import replace

    from experiments import study
    from toolkit.agents import ensemble

    calls, evals, fenced = [], [], []
    monkeypatch.setattr(study, "toolkit", lambda out, *args: calls.append(args))
    monkeypatch.setattr(study, "evaluate", lambda out, arm, seed, *_: evals.append((arm, seed)))
    monkeypatch.setattr(ensemble, "make_fenced", lambda run, *a: fenced.append((run, a)) or run)
    scale = replace(study.SCALES["smoke"], seeds=(0, 1), ablation_seeds=(0,))
    study.run_study(tmp_path, scale, workers=1)
    assert fenced == [
        (tmp_path / f"dagger-s{k}-r2", (tmp_path / f"fenced-s{k}", 0.5, 1.0)) for k in (0, 1)
    ]
    assert [a for a, s in evals if s == 1][:3] == ["bc", "dagger", "fenced"]
    assert [(a, s) for a, s in evals if a in ("nogru", "depth")] == [
        ("nogru", 0), ("nogru", 1), ("depth", 0), ("depth", 1)
    ]  # fmt: skip
    assert [s for a, s in evals if a in ("bc-narrow", "scratch")] == [0, 0]
    assert sorted(s for a, s in evals if a == "dagger") == [0, 1]
    nogru_bc = [c for c in calls if c[0] == "pretrain" and "--no-gru" in c]
    assert [c[c.index("--seed") + 1] for c in nogru_bc] == ["0", "1"]
    depth_data = {c[c.index("--dataset") + 1] for c in calls if "depth-bc-s1" in " ".join(c)}
    assert depth_data == {str(tmp_path / "demos-depth")}
    no_narrow = replace(scale, seeds=(), chain_ablation_seeds=(), narrow_ablation=False)
    evals.clear()
    study.run_study(tmp_path / "v5", no_narrow, workers=1)
    assert [a for a, _ in evals] == ["straight", "expert", "shipped", "scratch"]


def test_the_expert_margin_reaches_collect_dagger_and_eval_only_when_set(tmp_path, monkeypatch):
    """The default margin adds no flag, so commands logged before it existed still resume."""
    from dataclasses import replace

    from experiments import study
    from toolkit.eval import runner

    calls, configs = [], []
    monkeypatch.setattr(study, "toolkit", lambda out, *args: calls.append(args))
    monkeypatch.setattr(runner, "evaluate", lambda cfg, where: configs.append(cfg))
    w = ["--workers", "1"]
    for margin in (0.2, 0.35):
        s = replace(study.SCALES["smoke"], expert_margin=margin)
        demos = study.collect_demos(tmp_path, f"d{margin}", (("columns", 0),), s, w)
        study.dagger_rounds(tmp_path, tmp_path / "bc", demos, s, 0, w, name=f"dg{margin}")
        study.evaluate(tmp_path, f"e{margin}", 0, "expert", ("train",), s, workers=1)
    flagged = [c for c in calls if "--expert-margin" in c]
    assert {c[0] for c in flagged} == {"collect", "dagger"}
    assert {c[c.index("--expert-margin") + 1] for c in flagged} == {"0.35"}
    assert len([c for c in calls if c[0] in ("collect", "dagger")]) == 2 * len(flagged)
    assert [c.expert_margin for c in configs] == [0.2, 0.35]


def test_a_seed_whose_evaluations_are_all_there_trains_nothing(tmp_path, monkeypatch):
    """What a fresh machine sees after `records.restore`: seed 0's unit is back, seed 1's
    is not; demos are collected only for the units that train. The `toolkit` calls are
    recorded, not run."""
    from dataclasses import replace

    from experiments import study

    calls = []
    monkeypatch.setattr(study, "toolkit", lambda out, *args: calls.append(args))
    monkeypatch.setattr(study, "evaluate", lambda *a: None)
    scale = replace(
        study.SCALES["smoke"], seeds=(0, 1), ablation_seeds=(), chain_ablation_seeds=(), fence=None
    )
    for arm, suites in (("bc", study.SUITES), ("dagger", study.SUITES), ("ours", study.SUITES),
                        ("dagger-it1", ("heldout",))):  # fmt: skip
        for suite in suites:
            (tmp_path / "eval" / f"{arm}-0" / suite).mkdir(parents=True)
            (tmp_path / "eval" / f"{arm}-0" / suite / "results.json").write_text("{}")
    study.run_study(tmp_path, scale, workers=1, store=tmp_path / "store")
    trained = [Path(c[c.index("--out") + 1]).name for c in calls
               if c[0] in ("pretrain", "dagger", "warmstart", "finetune")]  # fmt: skip
    assert trained == ["bc-s1", "dagger-s1-r1", "dagger-s1-r2", "warmstart-s1", "ours-s1"]
    assert [c[0] for c in calls].count("collect") == 2  # seed 1's demos, both families
    kept = sorted(p.name for p in (tmp_path / "store" / "eval").iterdir())
    assert kept == ["bc-0", "dagger-0", "dagger-it1-0", "ours-0"]  # seed 1 never evaluated
    calls.clear()
    seed0 = replace(scale, seeds=(0,))
    study.run_study(tmp_path, seed0, workers=1, store=tmp_path / "store")
    assert calls == []  # not even the demos


def test_v6_runs_the_shipped_policys_recipe_as_probes_v34_and_v35_ran_it(tmp_path, monkeypatch):
    """Study v6 is the recipe the shipped policy came from: the same demos (collect seeds 0-3
    of both wide families), BC and DAgger round as probe v35's seeds, path for path but the
    run names. The `toolkit` calls are recorded, not run."""
    from dataclasses import replace

    from experiments import probe_v31, probe_v35, study
    from toolkit.agents import ensemble

    def recorded(run) -> list[tuple[str, ...]]:
        calls = []
        monkeypatch.setattr(study, "toolkit", lambda out, *args: calls.append(args))
        run()
        paths = ("--out", "--init", "--dataset")
        return [
            tuple(a for i, a in enumerate(c) if i == 0 or c[i - 1] not in paths)
            for c in calls
            if c[0] in ("collect", "pretrain", "dagger")
        ]

    monkeypatch.setattr(study, "evaluate", lambda *a: None)
    for module in (probe_v31, probe_v35):
        monkeypatch.setattr(module, "evaluate", lambda *a: None)
    monkeypatch.setattr(probe_v35, "make_fenced", lambda *a: None)
    monkeypatch.setattr(ensemble, "make_fenced", lambda *a: None)
    v6 = replace(study.SCALES["v6"], seeds=(1,), ablation_seeds=(), chain_ablation_seeds=())
    ours = recorded(lambda: study.run_study(tmp_path / "v6", v6, workers=1))
    probe = recorded(lambda: probe_v35.run_probe(tmp_path / "v35", study.SCALES["full"], 1, (1,)))
    assert ours == probe
    assert [c[0] for c in ours] == ["collect"] * 8 + ["pretrain", "dagger"]
    assert ours[8][ours[8].index("--steps") + 1] == "24000"
    assert study.demo_parts(v6) == tuple((f, k) for f in ("columns", "cylinders") for k in range(4))


def test_progress_names_each_arm_whose_planned_seeds_are_not_all_evaluated(tmp_path):
    """A study written between sessions says what is still to run; a whole one says nothing."""
    from dataclasses import replace

    from experiments import study

    s = replace(study.SCALES["smoke"], seeds=(0, 1), ablation_seeds=(0,), chain_ablation_seeds=(0,))
    planned = study.planned_seeds(s)
    assert planned["bc"] == planned["fenced"] == (0, 1)
    assert planned["scratch"] == planned["nogru"] == planned["depth"] == (0,)
    assert "bc-narrow" in planned
    assert "bc-narrow" not in study.planned_seeds(study.SCALES["v6"])

    def evaluated(arm: str, seed: int, suites=study.SUITES) -> None:
        for suite in suites:
            (tmp_path / "eval" / f"{arm}-{seed}" / suite).mkdir(parents=True)
            (tmp_path / "eval" / f"{arm}-{seed}" / suite / "results.json").write_text("{}")

    for arm, seeds in planned.items():
        for seed in seeds:
            if (arm, seed) not in (("bc", 1), ("depth", 0)):
                evaluated(arm, seed, study.SUITES[:-1] if arm == "ours" and seed else study.SUITES)
    assert study.progress(tmp_path, s) == (
        "In progress; evaluated so far: `bc` 1 of 2 seeds, `ours` 1 of 2 seeds,"
        " `depth` 0 of 1 seeds."
    )
    evaluated("bc", 1)
    evaluated("depth", 0)
    evaluated("ours", 1, study.SUITES[-1:])
    assert study.progress(tmp_path, s) == ""
