"""The in-memory frame store: a dataset decoded once into contiguous arrays.

`LeRobotDataset.__getitem__` with `delta_timestamps` costs ~10 ms per stacked item; here a
4-stack is index arithmetic into one uint8 array. Stacks are clamped at episode starts
exactly as lerobot pads (the first frame repeats), which is also what the env shows at reset.
"""

from __future__ import annotations

import io
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import NamedTuple

import numpy as np
import torch

from toolkit.datasets.normalize import MinMaxNormalizer  # noqa: F401 (its old home)
from toolkit.datasets.schema import EXPERT_ACTION_KEY, IMAGE_KEY, SCENE_KEY, STATE_KEY
from toolkit.sim.drone import FRAME_STACK

STACK = FRAME_STACK


class DatasetError(ValueError):
    """A dataset directory that cannot be read as a toolkit LeRobot dataset."""


def _decode_into(frames: np.ndarray, images: list[bytes], start: int, stop: int) -> None:
    from PIL import Image

    for i in range(start, stop):
        with Image.open(io.BytesIO(images[i])) as img:
            frames[i] = np.asarray(img if img.mode == "L" else img.convert("L"))


def _column(table, name: str, dtype, width: int | None = None) -> np.ndarray:
    """A numeric (or fixed-size list) column as one contiguous array, without Python lists."""
    import pyarrow as pa

    col = table.column(name).combine_chunks()
    if pa.types.is_list(col.type) or pa.types.is_fixed_size_list(col.type):
        col = col.flatten()
    values = np.array(col.to_numpy(zero_copy_only=False), dtype=dtype)  # owned and writable
    return values.reshape(-1, width) if width else values


@dataclass
class FrameStore:
    frames: np.ndarray  # (N, H, W) uint8
    states: np.ndarray  # (N, 9) float32
    actions: np.ndarray  # (N, 3) float32
    rewards: np.ndarray  # (N,) float32
    dones: np.ndarray  # (N,) bool
    successes: np.ndarray  # (N,) bool
    episode_index: np.ndarray  # (N,) int64, 0..E-1
    starts: np.ndarray  # (E,) first frame of each episode
    ends: np.ndarray  # (E,) one past the last frame
    scenes: list[str]  # (E,) scene JSON per episode
    expert_actions: np.ndarray | None = None  # (N, 3) BC labels; `actions` when not given
    truncations: np.ndarray | None = None  # (N,) bool: step limit hit; none when not given

    def __post_init__(self) -> None:
        n = len(self.frames)
        if self.expert_actions is None:
            self.expert_actions = self.actions
        if self.truncations is None:
            self.truncations = np.zeros(n, dtype=bool)
        for name in (
            "states",
            "actions",
            "expert_actions",
            "rewards",
            "dones",
            "successes",
            "truncations",
            "episode_index",
        ):
            if len(getattr(self, name)) != n:
                raise DatasetError(f"{name} has {len(getattr(self, name))} rows, frames has {n}")
        self._start_of = self.starts[self.episode_index]
        self._last_of = self.ends[self.episode_index] - 1

    @property
    def terminals(self) -> np.ndarray:
        """(N,) bool: the step ended the episode in a terminal state (success or crash),
        from the data's own flags; a step-limit end is not terminal."""
        return self.dones & ~self.truncations

    @property
    def crashes(self) -> np.ndarray:
        """(N,) bool: the step ended the episode in a collision."""
        return self.terminals & ~self.successes

    def __len__(self) -> int:
        return len(self.frames)

    @property
    def num_episodes(self) -> int:
        return len(self.starts)

    @classmethod
    def load(cls, root: str | Path, threads: int = 1) -> FrameStore:
        """Decode a dataset directory written by `toolkit collect` (or any with our schema)."""
        import pyarrow as pa
        import pyarrow.parquet as pq
        from PIL import Image

        root = Path(root)
        files = sorted((root / "data").glob("chunk-*/file-*.parquet"))
        if not files:
            raise DatasetError(
                f"{root}: no data/chunk-*/file-*.parquet files; not a LeRobot v3 dataset"
            )
        try:
            table = pa.concat_tables([pq.read_table(f) for f in files]).sort_by("index")
        except (pa.ArrowInvalid, OSError) as e:
            raise DatasetError(f"{root}: unreadable parquet data ({e})") from None
        missing = {IMAGE_KEY, STATE_KEY, "action", "episode_index"} - set(table.column_names)
        if missing:
            raise DatasetError(f"{root}: missing feature(s) {', '.join(sorted(missing))}")
        images = table.column(IMAGE_KEY).combine_chunks().field("bytes").to_pylist()
        if not images:
            raise DatasetError(f"{root}: holds no frames")
        with Image.open(io.BytesIO(images[0])) as first:
            width, height = first.size
        frames = np.empty((len(images), height, width), dtype=np.uint8)
        # One thread by default: PIL holds the GIL for most of a small PNG's decode.
        bounds = np.linspace(0, len(images), threads + 1).astype(int)
        if threads == 1:
            _decode_into(frames, images, 0, len(images))
        else:
            with ThreadPoolExecutor(threads) as pool:
                list(
                    pool.map(
                        lambda k: _decode_into(frames, images, bounds[k], bounds[k + 1]),
                        range(threads),
                    )
                )

        def col(name, dtype, width=None):
            return _column(table, name, dtype, width)

        episode = col("episode_index", np.int64)
        if np.any(np.diff(episode) < 0):
            raise DatasetError(f"{root}: episodes are not contiguous")
        _, starts, counts = np.unique(episode, return_index=True, return_counts=True)
        dense = np.repeat(np.arange(len(starts)), counts)
        scenes = (
            [table.column(SCENE_KEY)[int(s)].as_py() for s in starts]
            if SCENE_KEY in table.column_names
            else []
        )
        n = len(frames)
        zeros = np.zeros(n, dtype=bool)
        return cls(
            frames=frames,
            states=np.asarray(table.column(STATE_KEY).to_pylist(), dtype=np.float32),
            actions=np.asarray(table.column("action").to_pylist(), dtype=np.float32),
            rewards=col("next.reward", np.float32).reshape(n)
            if "next.reward" in table.column_names
            else np.zeros(n, np.float32),
            dones=col("next.done", bool).reshape(n) if "next.done" in table.column_names else zeros,
            successes=col("next.success", bool).reshape(n)
            if "next.success" in table.column_names
            else zeros,
            episode_index=dense,
            starts=starts.astype(np.int64),
            ends=(starts + counts).astype(np.int64),
            scenes=scenes,
            expert_actions=np.asarray(table.column(EXPERT_ACTION_KEY).to_pylist(), np.float32)
            if EXPERT_ACTION_KEY in table.column_names
            else None,
            truncations=col("next.truncated", bool).reshape(n)
            if "next.truncated" in table.column_names
            else None,
        )

    # -- index arithmetic -------------------------------------------------------------------
    def stack_indices(self, idx: np.ndarray, stack: int = STACK) -> np.ndarray:
        """(B, stack) frame indices, oldest first, clamped at each episode's first frame."""
        idx = np.asarray(idx, dtype=np.int64)
        offsets = np.arange(-(stack - 1), 1)
        return np.maximum(idx[:, None] + offsets, self._start_of[idx][:, None])

    def next_index(self, idx: np.ndarray) -> np.ndarray:
        """The following frame, held at an episode's last frame (where done is set)."""
        idx = np.asarray(idx, dtype=np.int64)
        return np.minimum(idx + 1, self._last_of[idx])

    def stacks(self, idx: np.ndarray, stack: int = STACK) -> np.ndarray:
        return self.frames[self.stack_indices(idx, stack)]

    def episode(self, e: int) -> slice:
        return slice(int(self.starts[e]), int(self.ends[e]))

    def split_episodes(self, val_fraction: float, seed: int) -> tuple[np.ndarray, np.ndarray]:
        """Train and validation frame indices, split by whole episodes."""
        rng = np.random.default_rng(seed)
        order = rng.permutation(self.num_episodes)
        n_val = max(1, round(val_fraction * self.num_episodes)) if self.num_episodes > 1 else 0
        val_eps = np.sort(order[:n_val])
        val = np.isin(self.episode_index, val_eps)
        return np.flatnonzero(~val), np.flatnonzero(val)


class Batch(NamedTuple):
    image: torch.Tensor  # (B, 4, H, W) uint8
    state: torch.Tensor  # (B, 9) float32, raw
    action: torch.Tensor  # (B, 3) as sent to the env
    reward: torch.Tensor  # (B,)
    next_image: torch.Tensor  # (B, 4, H, W) uint8
    next_state: torch.Tensor  # (B, 9)
    done: torch.Tensor  # (B,) float32, 1 at an episode's last transition
    index: torch.Tensor  # (B,) frame indices
    expert_action: torch.Tensor  # (B, 3) the BC label (== action unless noise was injected)


class TransitionSampler:
    """Uniform minibatches of transitions (with next-observation stacks) as torch tensors."""

    def __init__(self, store: FrameStore, indices: np.ndarray | None = None, seed: int = 0) -> None:
        self.store = store
        self.indices = (
            np.arange(len(store)) if indices is None else np.asarray(indices, dtype=np.int64)
        )
        if len(self.indices) == 0:
            raise DatasetError("no transitions to sample from")
        self.rng = np.random.default_rng(seed)
        self.frames = self._frames = torch.from_numpy(store.frames)
        self.states = self._states = torch.from_numpy(store.states)
        self._actions = torch.from_numpy(store.actions)
        self.expert_actions = self._expert_actions = torch.from_numpy(store.expert_actions)
        self._rewards = torch.from_numpy(store.rewards)
        self._dones = torch.from_numpy(store.dones.astype(np.float32))

    def batch(self, idx: np.ndarray) -> Batch:
        s = self.store
        nxt = s.next_index(idx)
        t = torch.from_numpy
        return Batch(
            image=self._frames[t(s.stack_indices(idx))],
            state=self._states[t(idx)],
            action=self._actions[t(idx)],
            reward=self._rewards[t(idx)],
            next_image=self._frames[t(s.stack_indices(nxt))],
            next_state=self._states[t(nxt)],
            done=self._dones[t(idx)],
            index=t(np.asarray(idx, dtype=np.int64)),
            expert_action=self._expert_actions[t(idx)],
        )

    def sample(self, batch_size: int) -> Batch:
        return self.batch(self.indices[self.rng.integers(0, len(self.indices), batch_size)])
