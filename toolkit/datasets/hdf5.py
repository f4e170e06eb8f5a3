"""HDF5 interchange: the robomimic layout (export and import) and Minari (export)."""

from __future__ import annotations

import json
import shutil
import warnings
from pathlib import Path

import numpy as np

from toolkit.datasets.memory import DatasetError, FrameStore
from toolkit.datasets.schema import FPS, TASK, frame
from toolkit.datasets.writer import create_dataset
from toolkit.utils.quiet import quiet_lerobot


def export_robomimic(root: str | Path, path: str | Path) -> dict:
    """`data/demo_i/{obs/{image,state}, next_obs/{image,state}, actions, expert_actions,
    rewards, dones, success}`.

    Frames are single (72, 128) uint8 images; stack them when reading. An episode's last
    next_obs repeats its last obs (the dataset has no frame after the end)."""
    import h5py

    store = FrameStore.load(root)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with h5py.File(path, "w") as f:
        data = f.create_group("data")
        total = 0
        for e in range(store.num_episodes):
            sl = store.episode(e)
            idx = np.arange(sl.start, sl.stop)
            nxt = store.next_index(idx)
            g = data.create_group(f"demo_{e}")
            for group, rows in (("obs", idx), ("next_obs", nxt)):
                og = g.create_group(group)
                og.create_dataset(
                    "image", data=store.frames[rows], compression="gzip", compression_opts=4
                )
                og.create_dataset("state", data=store.states[rows])
            g.create_dataset("actions", data=store.actions[sl])
            g.create_dataset("expert_actions", data=store.expert_actions[sl])
            g.create_dataset("rewards", data=store.rewards[sl])
            g.create_dataset("dones", data=store.dones[sl].astype(np.uint8))
            g.create_dataset("success", data=store.successes[sl].astype(np.uint8))
            g.create_dataset("truncated", data=store.truncations[sl].astype(np.uint8))
            g.attrs["num_samples"] = sl.stop - sl.start
            g.attrs["scene"] = store.scenes[e] if store.scenes else ""
            total += sl.stop - sl.start
        data.attrs["total"] = total
        data.attrs["env_args"] = json.dumps(
            {"env_name": "toolkit/UavAvoid-v0", "type": "gymnasium", "env_kwargs": {"fps": FPS}}
        )
        data.attrs["fps"] = FPS
        data.attrs["task"] = TASK
    return {"episodes": store.num_episodes, "frames": total, "path": str(path)}


def import_robomimic(path: str | Path, out: str | Path) -> dict:
    """A robomimic-layout HDF5 (as exported above) back into a LeRobot v3 dataset."""
    import h5py

    path, out = Path(path), Path(out)
    if out.exists() and any(out.iterdir()):
        raise DatasetError(f"{out}: exists and is not empty")
    try:
        f = h5py.File(path, "r")
    except OSError as e:
        raise DatasetError(f"{path}: not a readable HDF5 file ({e})") from None
    with f:
        if "data" not in f:
            raise DatasetError(f"{path}: no 'data' group; not robomimic layout")
        demos = sorted(f["data"].keys(), key=lambda k: int(k.split("_")[-1]))
        if not demos:
            raise DatasetError(f"{path}: no demos under data/")
        shape = f["data"][demos[0]]["obs"]["image"].shape[1:]
        ds = create_dataset(out, *shape)
        for name in demos:
            g = f["data"][name]
            for key in ("obs/image", "obs/state", "actions", "rewards", "dones"):
                if key not in g:
                    raise DatasetError(f"{path}: data/{name}/{key} missing")
            images, states = g["obs"]["image"][()], g["obs"]["state"][()]
            actions, rewards, dones = g["actions"][()], g["rewards"][()], g["dones"][()]
            expert = g["expert_actions"][()] if "expert_actions" in g else actions
            zeros = np.zeros(len(actions), np.uint8)
            success = g["success"][()] if "success" in g else zeros
            truncated = g["truncated"][()] if "truncated" in g else zeros
            scene = g.attrs.get("scene", "")
            for t in range(len(actions)):
                ds.add_frame(
                    frame(
                        images[t],
                        states[t],
                        actions[t],
                        float(rewards[t]),
                        bool(dones[t]),
                        bool(success[t]),
                        str(scene),
                        expert[t],
                        bool(truncated[t]),
                    )
                )
            with quiet_lerobot():
                ds.save_episode()
        ds.finalize()
    return {"episodes": len(demos), "root": str(out)}


# -- Minari -----------------------------------------------------------------------------------
def export_minari(
    root: str | Path, out: str | Path, dataset_id: str = "uav-toolkit/expert-v0"
) -> dict:
    """A Minari dataset under `out` (its MINARI_DATASETS_PATH), built with minari's own API.

    Observations are dicts of one (72, 128) frame and the 9-d state; each episode gets its
    last observation repeated as the final one, since Minari wants T + 1 observations."""
    import os

    try:
        import minari
        from minari.data_collector import EpisodeBuffer
    except ImportError:
        raise DatasetError(
            "--format minari needs the optional extra: pip install 'uav-toolkit[minari]'"
        ) from None
    from gymnasium import spaces

    store = FrameStore.load(root)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    old = os.environ.get("MINARI_DATASETS_PATH")
    os.environ["MINARI_DATASETS_PATH"] = str(out.resolve())
    try:
        target = out / dataset_id.replace("/", os.sep)
        if target.exists():
            shutil.rmtree(target)
        buffers = []
        for e in range(store.num_episodes):
            sl = store.episode(e)
            obs_idx = np.append(np.arange(sl.start, sl.stop), sl.stop - 1)
            n, last = sl.stop - sl.start, sl.stop - 1
            terminal = bool(store.terminals[last])
            buffers.append(
                EpisodeBuffer(
                    id=e,
                    observations={"image": store.frames[obs_idx], "state": store.states[obs_idx]},
                    actions=store.actions[sl],
                    rewards=store.rewards[sl].astype(np.float64),
                    terminations=np.r_[np.zeros(n - 1, bool), [terminal]],
                    truncations=np.r_[np.zeros(n - 1, bool), [not terminal]],
                    infos={},
                )
            )
        h, w = store.frames.shape[1:]
        obs_space = spaces.Dict(
            {
                "image": spaces.Box(0, 255, (h, w), np.uint8),
                "state": spaces.Box(-1e4, 1e4, (9,), np.float32),
            }
        )
        with warnings.catch_warnings():  # minari's advice on authorship and permalinks
            warnings.simplefilter("ignore", UserWarning)
            minari.create_dataset_from_buffers(
                dataset_id,
                buffers,
                env=None,
                algorithm_name="OMPL expert (uav-toolkit)",
                action_space=spaces.Box(-1, 1, (3,), np.float32),
                observation_space=obs_space,
                description=f"{TASK}; exported from {root}",
                author="uav-toolkit",
                jpeg_encoding=False,
            )
    finally:
        if old is None:
            os.environ.pop("MINARI_DATASETS_PATH", None)
        else:
            os.environ["MINARI_DATASETS_PATH"] = old
    return {"episodes": store.num_episodes, "dataset_id": dataset_id, "path": str(out)}
