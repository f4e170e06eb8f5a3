import json

import imageio.v3 as iio

from toolkit.demo import DemoSizes, run_demo


def test_demo_writes_plots_and_gifs(tmp_path):
    sizes = DemoSizes(
        expert_episodes=2,
        bc_steps=4,
        warmstart_steps=8,
        finetune_steps=20,
        eval_episodes=1,
        workers=1,
        max_episode_steps=15,
    )
    summary = run_demo(tmp_path, seed=0, families=("columns", "walls"), sizes=sizes)
    assert json.loads((tmp_path / "summary.json").read_text()) == summary
    pipeline = summary.pop("pipeline")
    report = (tmp_path / "report" / "report.md").read_text()
    assert pipeline["report"].endswith("report.md")
    for policy in ("expert", "bc", "finetune"):
        assert f"| {policy} |" in report or f"| {policy}" in report
    expert = summary.pop("expert_dataset")
    shipped = summary.pop("shipped", None)
    if shipped is not None:  # the shipped policy and the straight line, side by side
        assert set(shipped["success"]) == {"shipped", "straight"}
        assert set(shipped["success"]["shipped"]) == set(shipped["success"]["straight"])
        assert shipped["figures"] and all(iio.imread(f).std() > 5 for f in shipped["figures"])
    assert set(summary) == {"columns", "walls"}
    assert expert["episodes"] == 2 and expert["expert_success"] == 1.0
    assert iio.imread(tmp_path / "expert_0.png").std() > 5
    for family, row in summary.items():
        assert row["outcome"] in {"success", "crash", "timeout"}
        gif = iio.imread(tmp_path / f"{family}_camera.gif")
        # One frame per observation, 3x upscaled (the GIF writer may merge repeats).
        assert gif.shape[1:3] == (216, 384) and 10 < gif.shape[0] <= row["steps"] + 1
        assert gif.std() > 5
        png = iio.imread(tmp_path / f"{family}_trajectory.png")
        assert png.std() > 5
        assert (tmp_path / f"{family}-0000.json").exists()
    # The scripted pilot gets through the paper's training family.
    assert summary["columns"]["outcome"] == "success"


def test_toolkit_demo_runs_the_whole_pipeline_at_tiny_scale(tmp_path, capsys):
    from toolkit.cli import main

    out = tmp_path / "demo"
    argv = ["demo", "--out", str(out), "--expert-episodes", "2", "--bc-steps", "4"]
    argv += ["--warmstart-steps", "8", "--finetune-steps", "20", "--eval-episodes", "1"]
    argv += ["--max-episode-steps", "15", "--workers", "1"]
    assert main(argv) == 0
    printed = capsys.readouterr().out
    assert f"report: {out}/report/report.md" in printed
    report = (out / "report" / "report.md").read_text()
    # Every policy on every suite: the train row, the five held-out families, moved-start.
    for row in ("train/columns", "heldout/boxes", "heldout/walls", "moved-start"):
        assert row in report
    for policy in ("expert", "straight", "bc", "finetune"):
        for suite in ("train", "heldout", "moved-start"):
            results = json.loads((out / f"eval_{policy}_{suite}" / "results.json").read_text())
            assert all(s["episodes"] == 1 for s in results["suites"].values())
    summary = json.loads((out / "summary.json").read_text())
    assert summary["expert_dataset"]["episodes"] == 2
    assert 0 <= summary["pipeline"]["finetune_eval_success"] <= 1
