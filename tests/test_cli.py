import json
import subprocess
import sys

import numpy as np
import pytest

from toolkit.cli import main
from toolkit.sim.families import sample_scene
from toolkit.sim.scene import Scene


def test_scene_sample_and_show(tmp_path, capsys):
    out = tmp_path / "s.json"
    assert main(["scene", "sample", "--family", "capsules", "--seed", "4", "--out", str(out)]) == 0
    assert Scene.load(out) == sample_scene("capsules", 4)
    png = tmp_path / "s.png"
    assert main(["scene", "show", str(out), "--out", str(png)]) == 0
    import matplotlib.image as mpimg

    img = mpimg.imread(png)
    assert img.shape[0] > 300 and img.shape[1] > 300
    assert img[..., :3].std() > 0.05  # not blank
    assert "wrote" in capsys.readouterr().out


def test_bad_arguments_exit_2_with_one_line(tmp_path, cli_error):
    assert "invalid choice: 'cones'" in cli_error(
        ["scene", "sample", "--family", "cones", "--out", "x.json"]
    )
    assert "non-negative integer" in cli_error(
        ["scene", "sample", "--family", "walls", "--seed", "-3", "--out", "x.json"]
    )
    bad = tmp_path / "bad.json"
    bad.write_text(
        json.dumps(
            {
                "format": "toolkit-scene/1",
                "name": "x",
                "bounds": {"min": [0, 0, 0], "max": [1, 1, 1]},
                "start": {"position": [0.5, 0.5, 0.5]},
                "goal": {"position": [0.5, 0.5, 0.9]},
                "obstacles": [{"type": "cone", "pos": [0, 0, 0], "size": [1]}],
            }
        )
    )
    err = cli_error(["scene", "show", str(bad), "--out", str(tmp_path / "b.png")])
    assert "bad.json: obstacles[0].type: unknown type 'cone'" in err
    err = cli_error(
        ["scene", "show", str(tmp_path / "none.json"), "--out", str(tmp_path / "b.png")]
    )
    assert "none.json: cannot read" in err
    assert "--out must end in .png" in cli_error(
        ["scene", "show", str(bad), "--out", str(tmp_path / "b.jpg")]
    )


def test_console_script_is_installed(tmp_path):
    out = tmp_path / "w.json"
    run = subprocess.run(
        [
            sys.executable,
            "-m",
            "toolkit.cli",
            "scene",
            "sample",
            "--family",
            "walls",
            "--out",
            str(out),
        ],
        capture_output=True,
        text=True,
    )
    assert run.returncode == 0, run.stderr
    assert Scene.load(out).name == "walls-0000"
    bad = subprocess.run(
        [sys.executable, "-m", "toolkit.cli", "bench", "--only", "gpu"],
        capture_output=True,
        text=True,
    )
    assert bad.returncode == 2 and len(bad.stderr.strip().splitlines()) == 1


def test_bench_sim_rows(capsys):
    assert main(["bench", "--only", "sim", "--quick", "--json"]) == 0
    rows = {r["name"]: r for r in json.loads(capsys.readouterr().out)}
    for name in (
        "sim/physics",
        "sim/render_gl",
        "sim/render_raycast",
        "sim/env_gl",
        "sim/env_raycast",
    ):
        assert rows[name]["value"] > 0
    # Rows and targets only: how fast the machine runs is the benchmark's to report.
    for name in ("sim/env_gl_vs_ideal", "sim/env_raycast_vs_ideal"):
        assert rows[name]["value"] > 0 and rows[name]["target"] == 0.85
    expected = rows["sim/render_raycast"]["value"] / rows["sim/render_gl"]["value"]
    assert rows["sim/raycast_vs_gl"]["value"] == pytest.approx(expected)
    assert np.isfinite([r["value"] for r in rows.values()]).all()


def test_collect_and_merge_print_only_their_own_progress(tmp_path, capfd):
    """No `datasets` "Map"/"Generating train split" bars, no lerobot tqdm loops and no
    torchcodec warning: one bar per long step, then the summary line."""
    out = tmp_path / "c"
    assert main(["collect", "--family", "spheres", "--seed", "3", "--episodes", "3",
                 "--block-size", "2", "--out", str(out)]) == 0  # fmt: skip
    assert main(["dataset", "merge", str(tmp_path / "m"), str(out), str(out)]) == 0
    captured = capfd.readouterr()
    text = captured.out + captured.err
    for noise in ("Map", "Generating train split", "Processing", "Copy data", "torchcodec"):
        assert noise not in text, noise
    assert "collect:" in captured.err  # our own bar
    assert "3 episodes" in captured.out and "merged 2 datasets, 6 episodes" in captured.out


def test_a_missing_extra_prints_a_skipped_bench_row(monkeypatch):
    import sys

    from toolkit.bench import format_table, load_workload

    monkeypatch.setitem(sys.modules, "ray", None)  # import ray now raises ImportError
    rows = load_workload("collect")._ray_rows(None, 0, None, 0.0, 0.0)
    assert rows and "uav-toolkit[ray]" in rows[0]["skipped"]
    table = format_table([*rows, {"name": "x/y", "value": 2.0, "unit": "ratio", "target": 1}])
    assert "| collect/ray_vs_process_pool | skipped |" in table and "| x/y | 2 |" in table


def test_flag_defaults_are_the_configs_defaults():
    import dataclasses

    from toolkit.agents.bc import BCConfig
    from toolkit.agents.dagger import DaggerConfig
    from toolkit.agents.ddpg import DDPGConfig
    from toolkit.agents.online import OnlineConfig
    from toolkit.agents.warmstart import WarmstartConfig
    from toolkit.cli import BC_FLAGS, ONLINE_DEMO_FLAGS, ONLINE_FLAGS, build_parser

    parse = build_parser().parse_args
    pre = parse(["pretrain", "--dataset", "d", "--out", "o"])
    assert {n: getattr(pre, n) for n in BC_FLAGS} == {n: getattr(BCConfig(), n) for n in BC_FLAGS}
    dag = parse(["dagger", "--init", "i", "--dataset", "d", "--out", "o"])
    bc = DaggerConfig().bc
    assert {n: getattr(dag, n) for n in BC_FLAGS} == {n: getattr(bc, n) for n in BC_FLAGS}
    fine = parse(["finetune", "--init", "i", "--dataset", "d", "--out", "o"])
    names = ONLINE_FLAGS + ONLINE_DEMO_FLAGS
    assert {n: getattr(fine, n) for n in names} == {n: getattr(OnlineConfig(), n) for n in names}
    assert (fine.batch_size, fine.bc_weight) == (DDPGConfig().batch_size, DDPGConfig().bc_weight)
    warm = parse(["warmstart", "--dataset", "d", "--init", "i", "--out", "o"])
    assert warm.steps == WarmstartConfig().steps
    # The CLI builds the very config a library caller gets by default.
    from toolkit.cli import _online_config

    assert _online_config(fine, True) == OnlineConfig()
    assert dataclasses.asdict(_online_config(fine, True).ddpg) == dataclasses.asdict(DDPGConfig())


def test_collect_eval_dagger_and_demo_flags_come_from_their_configs():
    from toolkit.agents.dagger import DaggerConfig
    from toolkit.cli import COLLECT_FLAGS, DAGGER_FLAGS, DEMO_FLAGS, EVAL_FLAGS, build_parser
    from toolkit.collect.collector import CollectConfig
    from toolkit.demo import DemoSizes
    from toolkit.eval.runner import EvalConfig

    parse = build_parser().parse_args
    cases = [
        (["collect", "--episodes", "1", "--out", "o"], COLLECT_FLAGS, CollectConfig(episodes=1)),
        (
            ["eval", "--policy", "straight", "--suite", "train", "--episodes", "1", "--out", "o"],
            EVAL_FLAGS,
            EvalConfig(policy="straight", episodes=1, suite="train"),
        ),
        (["dagger", "--init", "i", "--dataset", "d", "--out", "o"], DAGGER_FLAGS, DaggerConfig()),
        (["demo"], DEMO_FLAGS, DemoSizes()),
    ]
    for argv, names, config in cases:
        args = parse(argv)
        assert {n: getattr(args, n) for n in names} == {n: getattr(config, n) for n in names}
    assert parse(["eval", "--policy", "p", "--suite", "train", "--episodes", "1", "--out", "o",
                  "--no-videos"]).videos is False  # fmt: skip
    assert parse(["collect", "--episodes", "1", "--out", "o", "--keep-failures"]).keep_failures
