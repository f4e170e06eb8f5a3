"""`toolkit demo` once, at a tiny scale: the scripted flights' figures and GIFs, the
shipped policy beside the straight line, and every stage of the pipeline through to the
report (one run: the demo is the slowest thing the tests do)."""

import json

import imageio.v3 as iio

from toolkit.sim.families import FAMILIES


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
        assert f"| {policy}" in report
        for suite in ("train", "heldout", "moved-start"):
            results = json.loads((out / f"eval_{policy}_{suite}" / "results.json").read_text())
            assert all(s["episodes"] == 1 for s in results["suites"].values())
    summary = json.loads((out / "summary.json").read_text())
    pipeline = summary.pop("pipeline")
    assert pipeline["report"].endswith("report.md")
    assert 0 <= pipeline["finetune_eval_success"] <= 1
    expert = summary.pop("expert_dataset")
    assert expert["episodes"] == 2 and expert["expert_success"] == 1.0
    assert iio.imread(out / "expert_0.png").std() > 5
    shipped = summary.pop("shipped", None)
    if shipped is not None:  # the shipped policy, fenced and not, and the straight line
        assert set(shipped["success"]) == {"shipped", "fenced", "straight"}
        assert set(shipped["success"]["shipped"]) == set(shipped["success"]["straight"])
        assert shipped["figures"] and all(iio.imread(f).std() > 5 for f in shipped["figures"])
    assert set(summary) == set(FAMILIES)
    for family, row in summary.items():
        assert row["outcome"] in {"success", "crash", "timeout"}
        gif = iio.imread(out / f"{family}_camera.gif")
        # One frame per observation, 3x upscaled (the GIF writer may merge repeats).
        assert gif.shape[1:3] == (216, 384) and 10 < gif.shape[0] <= row["steps"] + 1
        assert gif.std() > 5
        assert iio.imread(out / f"{family}_trajectory.png").std() > 5
        assert (out / f"{family}-0000.json").exists()
    # The scripted pilot gets through the paper's training family.
    assert summary["columns"]["outcome"] == "success"
