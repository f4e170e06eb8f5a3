"""Writing LeRobot v3 datasets: the one `create_dataset` call, the merge and the trim
(lerobot's own `aggregate_datasets` and `delete_episodes`), and the dataset card."""

from __future__ import annotations

import os
import shutil
from pathlib import Path

from toolkit.datasets.memory import DatasetError
from toolkit.datasets.schema import FPS, REPO_ID, features
from toolkit.sim.drone import DEFAULT_HFOV, DEFAULT_IMAGE, DEFAULT_YAW, MAX_SPEED
from toolkit.utils.quiet import quiet_lerobot


def create_dataset(
    root: Path,
    height: int = 72,
    width: int = 128,
    image: str = DEFAULT_IMAGE,
    hfov_deg: float = DEFAULT_HFOV,
    yaw: str = DEFAULT_YAW,
):
    """An empty dataset of our schema at `root` (frames as PNG images, no video)."""
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    return LeRobotDataset.create(
        REPO_ID,
        fps=FPS,
        features=features(height, width, image, hfov_deg, yaw),
        root=root,
        use_videos=False,
        image_writer_threads=2,
        video_backend="pyav",
    )


def open_lerobot(root: Path, **kwargs):
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    try:
        return LeRobotDataset(REPO_ID, root=root, video_backend="pyav", **kwargs)
    except Exception as e:  # lerobot raises many kinds for a broken directory
        raise DatasetError(f"{root}: lerobot cannot load it ({type(e).__name__}: {e})") from None


def aggregate(roots: list[Path], out: Path, pack: bool = False) -> None:
    """Concatenate `roots` into a new dataset at `out` with lerobot's own merge. Each
    source's data files are kept as they are unless `pack` (lerobot's default): packing
    rereads and rewrites the growing shard once per source, O(N^2) in N sources."""
    from lerobot.datasets.aggregate import aggregate_datasets

    with quiet_lerobot():
        aggregate_datasets(
            [REPO_ID] * len(roots), REPO_ID, roots=roots, aggr_root=out, concatenate_data=pack
        )


def drop_last_episodes(root: Path, n: int, out: Path) -> Path:
    """A copy of `root` at `out` without its last `n` episodes."""
    from lerobot.datasets.dataset_tools import delete_episodes

    ds = open_lerobot(root)
    total = ds.meta.total_episodes
    with quiet_lerobot():
        delete_episodes(ds, list(range(total - n, total)), output_dir=out, repo_id=REPO_ID)
    return out


def replace_dataset(out: Path, roots: list[Path]) -> None:
    """Merge `roots` into `out`, replacing the dataset there (its other files stay): the
    merge goes to a temporary folder first, so a crash leaves the old dataset or none."""
    merged = out / ".merge.tmp"
    shutil.rmtree(merged, ignore_errors=True)
    aggregate(roots, merged)
    for name in ("meta", "data", "images", "videos"):
        shutil.rmtree(out / name, ignore_errors=True)
        if (merged / name).exists():
            os.replace(merged / name, out / name)
    shutil.rmtree(merged, ignore_errors=True)


def write_card(out: Path, rows: dict[str, str]) -> None:
    """The dataset's README.md, in the Hugging Face card format, with `rows` as its table."""
    table = "\n".join(f"| {k} | {v} |" for k, v in rows.items())
    card = f"""---
license: apache-2.0
task_categories: [robotics]
tags: [LeRobot, uav, obstacle-avoidance, expert-demonstrations, uav-toolkit]
---
# UAV obstacle avoidance: expert flights

Recorded by `toolkit collect` (uav-toolkit) as a LeRobot v3 dataset at {FPS} fps.

| | |
|---|---|
{table}

Features: `observation.images.front` (one grayscale frame per step; stack 4 when reading),
`observation.state` (position, velocity, goal - position), `action` (velocity command /
{MAX_SPEED:g} m/s, in [-1, 1]), `action.expert` (the expert's own command for the state: the label),
`next.reward` (the paper's eqs. 2-9), `next.done`, `next.success`, `next.truncated` (step
limit, not terminal), and `scene_spec` (the episode's toolkit-scene/1 JSON).
Task: "fly to the goal and avoid obstacles".
"""
    (out / "README.md").write_text(card)
