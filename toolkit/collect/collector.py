"""`toolkit collect`: expert flights into a LeRobot v3 dataset, crash-safe and resumable.

Episode i's scene and planner seed come from `SeedSequence(seed, spawn_key=(i,))`, so the
content never depends on the worker count. Attempts are grouped in blocks of
`block_size`; each block is its own finalized LeRobot dataset under `OUT/.shards/`,
written to a temporary name and renamed only once complete. A `kill -9` therefore loses
at most the blocks in flight, and rerunning the same command picks up the rest. When
enough episodes exist the blocks are merged with lerobot's `aggregate_datasets` into OUT.

Why not `LeRobotDataset.resume` on OUT itself: a v3 dataset that was never finalized has
open parquet files without footers and no episode metadata, and `resume` cannot open it.
"""

from __future__ import annotations

import json
import shutil
import time
from concurrent.futures import FIRST_COMPLETED, wait
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from toolkit.collect.card import card_rows
from toolkit.collect.expert import ExpertConfig, with_margin
from toolkit.collect.planner import PLANNERS, PlannerConfig
from toolkit.collect.seeds import digest_scenes
from toolkit.collect.worker import run_block
from toolkit.datasets.writer import drop_last_episodes, replace_dataset, write_card
from toolkit.sim.camera import CAMERAS, DEFAULT_CAMERA, DEFAULT_IMAGE, IMAGES
from toolkit.sim.drone import DEFAULT_HFOV, DEFAULT_YAW, HFOV_RANGE, YAWS
from toolkit.sim.families import FAMILIES, FamilyConfig
from toolkit.sim.scene import load_scene_dir
from toolkit.utils.backends import (
    DEFAULT_BACKEND,
    check_backend,
    make_executor,
    rollouts_in_process,
)
from toolkit.utils.errors import (
    ConfigError,
    require_choice,
    require_int,
    require_nonneg,
    require_range,
)

STATE_FILE = "collect.json"
SHARDS = ".shards"


@dataclass(frozen=True)
class CollectConfig:
    episodes: int
    family: str = "columns"
    seed: int = 0
    planner: str = "rrtconnect"
    camera: str = DEFAULT_CAMERA
    image: str = DEFAULT_IMAGE  # or "depth": inverse depth frames
    hfov_deg: float = DEFAULT_HFOV  # the camera's horizontal field of view, degrees
    yaw: str = DEFAULT_YAW  # or "velocity": the camera turns toward the commanded velocity
    # The expert's velocity-error term: 0.5 suits BC, 0 (labels from position alone) DAgger;
    # demos and DAgger flights must use the same (docs/probe_v4.md).
    velocity_gain: float = ExpertConfig.velocity_gain
    expert_margin: float = PlannerConfig.margin  # m beyond the drone's radius (with_margin)
    expert_slow: float = ExpertConfig.slow_radius  # m: the expert slows nearer obstacles
    scenes: str | None = None  # a directory of scene specs instead of a family
    endpoint_height: tuple[float, float] | None = None  # m; None: FamilyConfig's start/goal
    keep_failures: bool = False
    block_size: int = 10
    workers: int = 1
    max_attempt_factor: float = 3.0  # give up after this many attempts per wanted episode
    plan_checks: int = 200_000  # validity checks per OMPL attempt (a work bound, not seconds)
    action_noise: float = 0.0  # DART: std of the noise on the executed command
    backend: str = DEFAULT_BACKEND  # or "ray": blocks become Ray tasks (same seeds, same content)
    ray_address: str | None = None  # join this cluster; None starts a local Ray
    learner: str | None = None  # DAgger: this run flies, the expert labels every state
    fallback_radius: float = 0.0  # m off the expert's plan beyond which the expert flies
    scene_digest: str | None = field(default=None, compare=False)

    def __post_init__(self) -> None:
        for name in ("episodes", "workers", "block_size"):
            require_int(self, name, 1)
        require_int(self, "seed", 0)
        require_choice(self, "family", FAMILIES)
        require_choice(self, "planner", PLANNERS)
        require_choice(self, "camera", CAMERAS)
        require_choice(self, "image", IMAGES)
        require_choice(self, "yaw", YAWS)
        require_range(self, "hfov_deg", *HFOV_RANGE)
        for name in ("expert_slow", "fallback_radius"):
            require_nonneg(self, name)
        # the expert checks its own gain and margin
        with_margin(
            PlannerConfig(),
            ExpertConfig(velocity_gain=self.velocity_gain, slow_radius=self.expert_slow),
            self.expert_margin,
        )
        check_backend(self.backend, self.ray_address)
        if self.endpoint_height is not None:
            if self.scenes is not None:
                raise ConfigError("endpoint heights apply to a family's scenes, not --scenes")
            FamilyConfig(endpoint_height=self.endpoint_height)  # checks the range
        require_range(self, "action_noise", 0, 1, closed=True)

    def content_key(self) -> dict:
        """What decides the recorded content; a rerun must match it to reuse OUT."""
        keys = ("family", "seed", "planner", "camera", "keep_failures", "block_size", "plan_checks")
        key = {k: getattr(self, k) for k in keys}
        # each absent at its default, so older datasets still resume
        defaults = {"action_noise": 0.0, "image": DEFAULT_IMAGE, "hfov_deg": DEFAULT_HFOV,
                    "yaw": DEFAULT_YAW, "expert_slow": 0.0,
                    "velocity_gain": ExpertConfig.velocity_gain,
                    "expert_margin": PlannerConfig.margin}  # fmt: skip
        key |= {k: getattr(self, k) for k, d in defaults.items() if getattr(self, k) != d}
        if self.endpoint_height is not None:
            key["endpoint_height"] = list(self.endpoint_height)  # as the state file holds it
        if self.learner is not None:
            key["learner"] = self.learner
            key["fallback_radius"] = self.fallback_radius
        if self.scenes is not None:
            key["family"] = None
            key["scene_digest"] = self.scene_digest
        return key


# -- the driver -----------------------------------------------------------------------------
class CollectError(ConfigError):
    """Bad collection input (reported by the CLI in one line, exit status 2)."""


def _check_out(out: Path, cfg: CollectConfig) -> dict | None:
    state_path = out / STATE_FILE
    if state_path.exists():
        try:
            state = json.loads(state_path.read_text())
        except json.JSONDecodeError:
            raise CollectError(f"{state_path}: corrupt collection state; remove {out}") from None
        if state.get("config") != cfg.content_key():
            old, new = state.get("config", {}), cfg.content_key()
            diff = sorted(k for k in old.keys() | new.keys() if old.get(k) != new.get(k))
            raise CollectError(
                f"--out {out} was collected with a different config ({', '.join(diff)}); "
                "use a new --out"
            )
        return state
    if out.exists() and any(out.iterdir()):
        raise CollectError(f"--out {out} exists and is not a toolkit collection; use a new --out")
    return None


def _load_blocks(shards: Path) -> dict[int, dict]:
    done = {}
    if not shards.exists():
        return done
    for path in shards.iterdir():
        if ".tmp" in path.name:
            shutil.rmtree(path, ignore_errors=True)  # a block that was in flight at a crash
        elif path.name.startswith("block-") and (path / "block.json").exists():
            summary = json.loads((path / "block.json").read_text())
            done[summary["block"]] = summary
    return done


def _prefix(done: dict[int, dict], wanted: int) -> int | None:
    """Smallest B such that blocks 0..B are done and hold >= wanted episodes."""
    total, b = 0, 0
    while b in done:
        total += done[b]["recorded"]
        if total >= wanted:
            return b
        b += 1
    return None


def collect(cfg: CollectConfig, out: str | Path, progress: bool = True) -> dict:
    from tqdm import tqdm

    out = Path(out)
    scenes = None
    if cfg.scenes is not None:
        scenes = load_scene_dir(cfg.scenes)
        cfg = CollectConfig(**{**asdict(cfg), "scene_digest": digest_scenes(scenes)})
    state = _check_out(out, cfg)
    if state and state.get("complete") and state["complete"]["episodes"] == cfg.episodes:
        return state["complete"]
    shards = out / SHARDS
    shards.mkdir(parents=True, exist_ok=True)
    (out / STATE_FILE).write_text(
        json.dumps({"config": cfg.content_key(), "complete": None}, indent=1)
    )

    done = _load_blocks(shards)
    max_blocks = int(np.ceil(cfg.max_attempt_factor * cfg.episodes / cfg.block_size)) + 1
    pool, slots = make_executor(cfg.backend, cfg.workers, cfg.ray_address)  # fails first
    bar = tqdm(total=cfg.episodes, unit="ep", desc="collect", disable=not progress)
    t0, frames_new = time.perf_counter(), 0

    def report():
        recorded = sum(s["recorded"] for s in done.values())
        failed = sum(not r["recorded"] for s in done.values() for r in s["episodes"])
        bar.n = min(recorded, cfg.episodes)
        bar.set_postfix(
            frames_s=f"{frames_new / max(time.perf_counter() - t0, 1e-9):.0f}", failures=failed
        )
        bar.refresh()

    report()
    try:
        in_flight: dict = {}
        next_block = 0

        def scheduled_yield() -> int:
            """Episodes expected from blocks below next_block (in flight counted as full)."""
            return sum(
                s["recorded"] for b, s in done.items() if b < next_block
            ) + cfg.block_size * len(in_flight)

        while _prefix(done, cfg.episodes) is None:
            while (
                len(in_flight) < slots
                and next_block < max_blocks
                and scheduled_yield() < cfg.episodes
            ):
                block, next_block = next_block, next_block + 1
                if block in done:
                    continue
                if pool is None:
                    with rollouts_in_process():
                        done[block] = run_block(cfg, block, shards, scenes)
                    frames_new += done[block]["frames"]
                    report()
                else:
                    in_flight[pool.submit(run_block, cfg, block, shards, scenes)] = block
            if not in_flight:
                if _prefix(done, cfg.episodes) is None and next_block >= max_blocks:
                    got = sum(s["recorded"] for s in done.values())
                    raise CollectError(
                        f"only {got} of {cfg.episodes} episodes could be recorded in "
                        f"{next_block * cfg.block_size} attempts"
                    )
                continue
            finished, _ = wait(in_flight, return_when=FIRST_COMPLETED)
            for fut in finished:
                in_flight.pop(fut)
                summary = fut.result()
                done[summary["block"]] = summary
                frames_new += summary["frames"]
                report()
    finally:
        if pool is not None:
            pool.shutdown(cancel_futures=True)
        bar.close()
    last = _prefix(done, cfg.episodes)
    blocks = [done[b] for b in range(last + 1)]
    result = _merge(out, shards, blocks, cfg)
    write_card(out, card_rows(cfg, result))
    (out / STATE_FILE).write_text(
        json.dumps({"config": cfg.content_key(), "complete": result}, indent=1)
    )
    return result


def _merge(out: Path, shards: Path, blocks: list[dict], cfg: CollectConfig) -> dict:
    roots, surplus = [], sum(b["recorded"] for b in blocks) - cfg.episodes
    for b in blocks:
        if b["recorded"]:
            roots.append(shards / f"block-{b['block']:05d}" / "data")
    trim = shards / "trim.tmp"
    shutil.rmtree(trim, ignore_errors=True)
    if surplus > 0:  # drop the last block's extra episodes, latest first
        roots[-1] = drop_last_episodes(roots[-1], surplus, trim)
    replace_dataset(out, roots)
    shutil.rmtree(trim, ignore_errors=True)
    rows = [r for b in blocks for r in b["episodes"]]
    kept = [r for r in rows if r["recorded"]][: cfg.episodes]
    counts = {
        k: sum(r["outcome"] == k for r in rows)
        for k in ("success", "crash", "timeout", "unsolvable")
    }
    flown = [r for r in rows if r["outcome"] != "unsolvable"]
    return {
        "episodes": len(kept),
        "frames": int(sum(r["steps"] for r in kept)),
        "attempts": len(rows),
        "outcomes": counts,
        "expert_success": counts["success"] / max(len(flown), 1),
    }
