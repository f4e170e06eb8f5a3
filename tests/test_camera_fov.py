"""A wider camera end to end: collect through it, train on it, fly with it; never mix views."""

import json

import numpy as np

from tests.conftest import TINY
from toolkit.agents.checkpoint import read_config
from toolkit.cli import main
from toolkit.datasets import tools
from toolkit.datasets.memory import FrameStore
from toolkit.eval import runner
from toolkit.sim import env as env_module
from toolkit.sim.scene import Scene

STEPS = ["--steps", "4"]


def test_wide_camera_dataset_run_and_eval(tmp_path, tiny_dataset, cli_error, capsys, monkeypatch):
    data = tmp_path / "wide"
    argv = ["collect", "--episodes", "2", "--hfov-deg", "120", "--out", str(data)]
    argv += ["--family", TINY["family"], "--seed", str(TINY["seed"]), "--block-size", "2"]
    assert main(argv) == 0
    assert tools.info(data)["hfov_deg"] == 120.0 and tools.info(tiny_dataset)["hfov_deg"] == 90.0
    meta = json.loads((tiny_dataset / "meta" / "info.json").read_text())
    assert "info" not in meta["features"]["observation.images.front"]  # default: as before
    wide, narrow = FrameStore.load(data), FrameStore.load(tiny_dataset)
    # The same scenes and expert as the tiny dataset: the same flight, other pixels.
    first = wide.episode(0)
    assert np.array_equal(wide.states[first], narrow.states[narrow.episode(0)])
    assert not np.array_equal(wide.frames[first], narrow.frames[narrow.episode(0)])

    run = tmp_path / "bc-wide"
    assert main(["pretrain", "--dataset", str(data), "--out", str(run), *STEPS]) == 0
    assert read_config(run)["camera_hfov_deg"] == 120.0
    assert runner.policy_view(str(run)) == ("gray", 120.0, "goal")
    # The evaluation flies it through the camera it was trained on.
    built = []

    class Recording(env_module.UavAvoidEnv):
        def __init__(self, *a, **kw):
            super().__init__(*a, **kw)
            built.append(self.drone.camera_hfov_deg)

    monkeypatch.setattr(env_module, "UavAvoidEnv", Recording)
    runner._WORKER.clear()
    ev = tmp_path / "ev"
    assert main(["eval", "--policy", str(run), "--suite", "moved-start", "--episodes", "1",
                 "--out", str(ev), "--no-videos"]) == 0  # fmt: skip
    assert built == [120.0]
    view = json.loads((ev / "results.json").read_text())["view"]
    assert view == {"image": "gray", "hfov_deg": 120.0, "yaw": "goal"}
    runner._WORKER.clear()

    # Training on from a 90-degree run adopts the demos' camera (a fine-tune onto it) ...
    onto = tmp_path / "onto-wide"
    gray_run = tmp_path / "bc-narrow"
    assert main(["pretrain", "--dataset", str(tiny_dataset), "--out", str(gray_run), *STEPS]) == 0
    assert "camera_hfov_deg" not in read_config(gray_run)
    argv = ["pretrain", "--dataset", str(data), "--init", str(gray_run), "--out", str(onto)]
    assert main([*argv, *STEPS]) == 0
    assert runner.policy_view(str(onto)) == ("gray", 120.0, "goal")
    # ... but DAgger's learner must fly through the camera it was trained on,
    capsys.readouterr()  # cli_error wants the error line alone
    err = cli_error(["dagger", "--init", str(gray_run), "--dataset", str(data), "--out",
                     str(tmp_path / "y"), "--iterations", "1", "--episodes", "1"])  # fmt: skip
    assert "120 degrees across" in err and "sees 90" in err
    # ... the two views are never merged,
    err = cli_error(["dataset", "merge", str(tmp_path / "m"), str(data), str(tiny_dataset)])
    assert "cameras 90 and 120 degrees across" in err
    # ... nor are they ensembled, and a field of view outside the model's range is refused.
    err = cli_error(["ensemble", str(run), str(gray_run), "--out", str(tmp_path / "e")])
    assert "different cameras" in err
    err = cli_error(["collect", "--episodes", "1", "--hfov-deg", "175", "--out",
                     str(tmp_path / "z")])  # fmt: skip
    assert err.endswith("--hfov-deg must be in [10, 170), got 175.0")
    assert Scene.loads(wide.scenes[0]).name == Scene.loads(narrow.scenes[0]).name
