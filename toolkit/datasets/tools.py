"""`toolkit dataset`: info, validate and merge. HDF5 export/import is in `hdf5.py`, the
LeRobot writing itself in `writer.py`."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from toolkit.datasets.memory import DatasetError, FrameStore
from toolkit.datasets.schema import (
    FPS,
    IMAGE_KEY,
    TASK,
    features,
    image_hfov,
    image_kind,
    image_yaw,
)
from toolkit.datasets.writer import aggregate, open_lerobot
from toolkit.sim.scene import Scene, SceneError
from toolkit.utils.jsonio import read_json


def _info_json(root: Path) -> dict:
    path = root / "meta" / "info.json"
    if not path.exists():
        raise DatasetError(f"{root}: no meta/info.json; not a LeRobot v3 dataset")
    return read_json(path, DatasetError)


def image_of(root: str | Path) -> str:
    """The kind of frames a dataset holds: "gray" or "depth"."""
    return image_kind(_info_json(Path(root)))


def hfov_of(root: str | Path) -> float:
    """The horizontal field of view (degrees) of the camera a dataset's frames come from."""
    return image_hfov(_info_json(Path(root)))


def yaw_of(root: str | Path) -> str:
    """Where the camera of a dataset's frames pointed: "goal" or "velocity"."""
    return image_yaw(_info_json(Path(root)))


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
        "image": image_kind(meta),
        "hfov_deg": image_hfov(meta),
        "yaw": image_yaw(meta),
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
    out = Path(out)
    if out.exists() and any(out.iterdir()):
        raise DatasetError(f"{out}: exists and is not empty")
    roots = [Path(r) for r in roots]
    if len(roots) < 1:
        raise DatasetError("merge needs at least one input dataset")
    for r in roots:
        validate(r)
    kinds = sorted({image_of(r) for r in roots})
    if len(kinds) > 1:
        raise DatasetError(f"cannot merge {' and '.join(kinds)} frames into one dataset")
    views = sorted({hfov_of(r) for r in roots})
    if len(views) > 1:
        seen = " and ".join(f"{v:g}" for v in views)
        raise DatasetError(f"cannot merge frames from cameras {seen} degrees across")
    yaws = sorted({yaw_of(r) for r in roots})
    if len(yaws) > 1:
        raise DatasetError(f"cannot merge frames whose camera yaw was {' and '.join(yaws)}")
    aggregate(roots, out)
    return validate(out)


def scene_of(root: str | Path, episode: int) -> Scene:
    """Recover episode `episode`'s scene spec from a dataset directory."""
    store = FrameStore.load(root)
    if not 0 <= episode < store.num_episodes:
        raise DatasetError(f"{root}: no episode {episode} (it has {store.num_episodes})")
    return Scene.loads(store.scenes[episode])
