"""`toolkit dataset`: info, validate, merge, and HDF5 export/import (robomimic, Minari)."""

from __future__ import annotations

import json
import shutil
import warnings
from pathlib import Path

import numpy as np

from toolkit.datasets.memory import DatasetError, FrameStore
from toolkit.datasets.schema import FPS, IMAGE_KEY, REPO_ID, TASK, features, frame
from toolkit.sim.scene import Scene, SceneError
from toolkit.utils.jsonio import read_json
from toolkit.utils.quiet import quiet_lerobot


def _info_json(root: Path) -> dict:
    path = root / "meta" / "info.json"
    if not path.exists():
        raise DatasetError(f"{root}: no meta/info.json; not a LeRobot v3 dataset")
    return read_json(path, DatasetError)


def open_lerobot(root: Path, **kwargs):
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    try:
        return LeRobotDataset(REPO_ID, root=root, video_backend="pyav", **kwargs)
    except Exception as e:  # lerobot raises many kinds for a broken directory
        raise DatasetError(f"{root}: lerobot cannot load it ({type(e).__name__}: {e})") from None


def family_of(scene_json: str) -> str:
    name = json.loads(scene_json)["name"]
    return name.rsplit("-", 1)[0] if "-" in name else name


def info(root: str | Path) -> dict:
    root = Path(root)
    meta = _info_json(root)
    store = FrameStore.load(root)
    last = store.ends - 1
    stats = {}
    for key, values in (
        ("observation.state", store.states),
        ("action", store.actions),
        ("next.reward", store.rewards[:, None]),
    ):
        stats[key] = {
            "min": values.min(0).tolist(),
            "max": values.max(0).tolist(),
            "mean": values.mean(0).tolist(),
            "std": values.std(0).tolist(),
        }
    stats[IMAGE_KEY] = {
        "min": int(store.frames.min()),
        "max": int(store.frames.max()),
        "mean": float(store.frames.mean() / 255.0),
    }
    families: dict[str, int] = {}
    for s in store.scenes:
        families[family_of(s)] = families.get(family_of(s), 0) + 1
    return {
        "root": str(root),
        "episodes": store.num_episodes,
        "frames": len(store),
        "fps": meta.get("fps"),
        "expert_success": float(store.successes[last].mean()) if store.num_episodes else 0.0,
        "families": families,
        "episode_length": {
            "min": int((store.ends - store.starts).min()),
            "max": int((store.ends - store.starts).max()),
            "mean": float((store.ends - store.starts).mean()),
        },
        "stats": stats,
    }


# Added after the first datasets were written; readers treat a missing one as all False.
OPTIONAL_FEATURES = ("next.truncated",)


def validate(root: str | Path) -> dict:
    """Raise DatasetError naming the first problem; return a summary when all is well."""
    root = Path(root)
    meta = _info_json(root)
    want = features()
    have = meta.get("features", {})
    for key, spec in want.items():
        if key not in have and key in OPTIONAL_FEATURES:
            continue
        if key not in have:
            raise DatasetError(f"{root}: schema: feature {key!r} missing")
        if have[key]["dtype"] != spec["dtype"]:
            raise DatasetError(
                f"{root}: schema: {key} dtype {have[key]['dtype']!r}, expected {spec['dtype']!r}"
            )
        if tuple(have[key]["shape"]) != tuple(spec["shape"]):
            raise DatasetError(
                f"{root}: schema: {key} shape {have[key]['shape']}, expected {list(spec['shape'])}"
            )
    if meta.get("fps") != FPS:
        raise DatasetError(f"{root}: fps {meta.get('fps')}, expected {FPS}")
    ds = open_lerobot(root)
    store = FrameStore.load(root)
    if ds.meta.total_episodes != store.num_episodes or ds.meta.total_frames != len(store):
        raise DatasetError(
            f"{root}: counts disagree: meta says {ds.meta.total_episodes} episodes / "
            f"{ds.meta.total_frames} frames, data holds {store.num_episodes} / {len(store)}"
        )
    lengths = np.asarray(ds.meta.episodes["length"])
    if not np.array_equal(lengths, store.ends - store.starts):
        raise DatasetError(f"{root}: episode lengths in meta/episodes disagree with the data")
    for e, text in enumerate(store.scenes):
        try:
            Scene.loads(text)
        except SceneError as err:
            raise DatasetError(f"{root}: episode {e}: bad scene spec: {err}") from None
    if len(store.scenes) != store.num_episodes:
        raise DatasetError(f"{root}: scene specs missing")
    item = ds[len(ds) - 1]
    if item["task"] != TASK:
        raise DatasetError(f"{root}: task {item['task']!r}, expected {TASK!r}")
    return {"episodes": store.num_episodes, "frames": len(store)}


def merge(out: str | Path, roots: list[str | Path]) -> dict:
    """Concatenate datasets with lerobot's `aggregate_datasets`; scene specs travel along
    because they are a frame feature."""
    from lerobot.datasets.aggregate import aggregate_datasets

    out = Path(out)
    if out.exists() and any(out.iterdir()):
        raise DatasetError(f"{out}: exists and is not empty")
    roots = [Path(r) for r in roots]
    if len(roots) < 1:
        raise DatasetError("merge needs at least one input dataset")
    for r in roots:
        validate(r)
    with quiet_lerobot():
        aggregate_datasets([REPO_ID] * len(roots), REPO_ID, roots=roots, aggr_root=out)
    return validate(out)


# -- robomimic-layout HDF5 --------------------------------------------------------------------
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
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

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
        ds = LeRobotDataset.create(
            REPO_ID,
            fps=FPS,
            features=features(*shape),
            root=out,
            use_videos=False,
            image_writer_threads=2,
            video_backend="pyav",
        )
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


def scene_of(root: str | Path, episode: int) -> Scene:
    """Recover episode `episode`'s scene spec from a dataset directory."""
    store = FrameStore.load(root)
    if not 0 <= episode < store.num_episodes:
        raise DatasetError(f"{root}: no episode {episode} (it has {store.num_episodes})")
    return Scene.loads(store.scenes[episode])
