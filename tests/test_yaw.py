"""A camera that turns toward the flight, end to end: collect with it, train on it, fly
with it, fine-tune with it; never mix it with the held camera."""

import json

import numpy as np

from tests.conftest import TINY
from toolkit.agents.checkpoint import read_config, run_yaw
from toolkit.cli import main
from toolkit.datasets import tools
from toolkit.datasets.memory import FrameStore
from toolkit.eval import runner
from toolkit.sim import env as env_module

STEPS = ["--steps", "4"]


def test_turning_camera_dataset_run_and_eval(
    tmp_path, tiny_dataset, cli_error, capsys, monkeypatch
):  # fmt: skip
    data = tmp_path / "turning"
    argv = ["collect", "--episodes", "2", "--yaw", "velocity", "--out", str(data)]
    argv += ["--family", TINY["family"], "--seed", str(TINY["seed"]), "--block-size", "2"]
    assert main(argv) == 0
    assert tools.yaw_of(data) == "velocity" and tools.yaw_of(tiny_dataset) == "goal"
    assert tools.info(data)["yaw"] == "velocity"
    assert main(["dataset", "info", str(data)]) == 0
    assert "yaw turning toward the commanded velocity" in capsys.readouterr().out
    assert "turned toward the commanded velocity" in (data / "README.md").read_text()
    turning, held = FrameStore.load(data), FrameStore.load(tiny_dataset)
    # The same scenes and expert: nearly the same flight (the turns shift it by
    # centimetres), and other pixels once it turns.
    a, b = turning.episode(0), held.episode(0)
    n = min(a.stop - a.start, b.stop - b.start)
    np.testing.assert_allclose(turning.states[a][:n, :3], held.states[b][:n, :3], atol=0.1)
    assert not np.array_equal(turning.frames[a][:n], held.frames[b][:n])

    run = tmp_path / "bc-turning"
    assert main(["pretrain", "--dataset", str(data), "--out", str(run), *STEPS]) == 0
    assert read_config(run)["yaw"] == "velocity"
    assert runner.policy_view(str(run)) == ("gray", 90.0, "velocity")
    # The evaluation flies it with the camera it was trained with.
    built = []

    class Recording(env_module.UavAvoidEnv):
        def __init__(self, *a, **kw):
            super().__init__(*a, **kw)
            built.append(self.yaw)

    monkeypatch.setattr(env_module, "UavAvoidEnv", Recording)
    runner._WORKER.clear()
    ev = tmp_path / "ev"
    assert main(["eval", "--policy", str(run), "--suite", "moved-start", "--episodes", "1",
                 "--out", str(ev), "--no-videos"]) == 0  # fmt: skip
    assert built == ["velocity"]
    view = json.loads((ev / "results.json").read_text())["view"]
    assert view == {"image": "gray", "hfov_deg": 90.0, "yaw": "velocity"}
    runner._WORKER.clear()
    monkeypatch.undo()

    # Fine-tuning takes its init's camera, and records it where eval finds it.
    ft = tmp_path / "ft"
    assert main(["finetune", "--init", str(run), "--dataset", str(data), "--out", str(ft),
                 "--env-steps", "3", "--eval-every", "3", "--eval-episodes", "1",
                 "--max-episode-steps", "3"]) == 0  # fmt: skip
    assert run_yaw(read_config(ft)) == "velocity"
    assert runner.policy_view(str(ft)) == ("gray", 90.0, "velocity")

    # DAgger's learner must fly with the camera it was trained with,
    held_run = tmp_path / "bc-held"
    assert main(["pretrain", "--dataset", str(tiny_dataset), "--out", str(held_run), *STEPS]) == 0
    assert "yaw" not in read_config(held_run)  # default: as before
    capsys.readouterr()  # cli_error wants the error line alone
    err = cli_error(["dagger", "--init", str(held_run), "--dataset", str(data), "--out",
                     str(tmp_path / "y"), "--iterations", "1", "--episodes", "1"])  # fmt: skip
    assert "camera yaw is 'velocity'" in err and "'goal'" in err
    # ... the two are never merged, nor ensembled, and a bad mode is one line.
    err = cli_error(["dataset", "merge", str(tmp_path / "m"), str(data), str(tiny_dataset)])
    assert "camera yaw was goal and velocity" in err
    err = cli_error(["ensemble", str(run), str(held_run), "--out", str(tmp_path / "e")])
    assert "different cameras" in err and "yaw velocity" in err
    err = cli_error(["collect", "--episodes", "1", "--yaw", "sideways", "--out",
                     str(tmp_path / "z")])  # fmt: skip
    assert "sideways" in err
