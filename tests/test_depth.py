"""Depth frames end to end: collect them, train on them, fly with them; never mix kinds."""

import numpy as np

from tests.conftest import TINY
from toolkit.agents.checkpoint import read_config
from toolkit.cli import main
from toolkit.datasets import tools
from toolkit.datasets.memory import FrameStore
from toolkit.eval.runner import policy_view

STEPS = ["--steps", "4"]


def test_depth_dataset_run_and_eval(tmp_path, tiny_dataset, cli_error, capsys):
    data = tmp_path / "depth"
    argv = ["collect", "--episodes", "2", "--image", "depth", "--out", str(data)]
    argv += ["--family", TINY["family"], "--seed", str(TINY["seed"]), "--block-size", "2"]
    assert main(argv) == 0
    assert tools.info(data)["image"] == "depth" and tools.info(tiny_dataset)["image"] == "gray"
    depth, gray = FrameStore.load(data), FrameStore.load(tiny_dataset)
    first = depth.episode(0)
    # The same scenes and expert as the gray tiny dataset: the same flight, other pixels.
    assert np.array_equal(depth.states[first], gray.states[gray.episode(0)])
    assert not np.array_equal(depth.frames[first], gray.frames[gray.episode(0)])

    run = tmp_path / "bc-depth"
    assert main(["pretrain", "--dataset", str(data), "--out", str(run), *STEPS]) == 0
    assert read_config(run)["image"] == "depth" and policy_view(str(run)) == ("depth", 90.0, "goal")
    ev = tmp_path / "ev"
    assert main(["eval", "--policy", str(run), "--suite", "moved-start", "--episodes", "1",
                 "--out", str(ev), "--no-videos"]) == 0  # fmt: skip
    assert (ev / "results.json").exists()

    gray_run = tmp_path / "bc-gray"
    assert main(["pretrain", "--dataset", str(tiny_dataset), "--out", str(gray_run), *STEPS]) == 0
    assert "image" not in read_config(gray_run)
    assert policy_view(str(gray_run)) == ("gray", 90.0, "goal")
    # A gray policy cannot be retrained or DAgger'd on depth frames.
    capsys.readouterr()  # cli_error wants the error line alone
    err = cli_error(["pretrain", "--dataset", str(data), "--init", str(gray_run),
                     "--out", str(tmp_path / "x"), *STEPS])  # fmt: skip
    assert "holds depth frames" in err
    err = cli_error(["dagger", "--init", str(gray_run), "--dataset", str(data), "--out",
                     str(tmp_path / "y"), "--iterations", "1", "--episodes", "1"])  # fmt: skip
    assert "holds depth frames" in err
    # ... nor are the two kinds merged.
    err = cli_error(["dataset", "merge", str(tmp_path / "m"), str(data), str(tiny_dataset)])
    assert "depth and gray frames" in err
