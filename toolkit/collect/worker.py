"""One block of a collection, flown in a worker process: its env and learner are built
once per process, its episodes go into a finalized LeRobot dataset under a temporary name
that is renamed only once complete (a block exists whole or not at all)."""

from __future__ import annotations

import json
import os
import shutil
import time
from pathlib import Path

from toolkit.collect.expert import ExpertConfig, with_margin
from toolkit.collect.planner import PlannerConfig
from toolkit.collect.rollout import fly_expert
from toolkit.collect.seeds import episode_seeds, scene_for
from toolkit.datasets.writer import create_dataset
from toolkit.sim.drone import DEFAULT_HFOV, DEFAULT_IMAGE, DEFAULT_YAW, DroneConfig
from toolkit.sim.scene import Scene
from toolkit.utils.quiet import quiet_lerobot

_ENV = None


def _worker_env(
    camera: str, image: str = DEFAULT_IMAGE, hfov_deg: float = DEFAULT_HFOV, yaw: str = DEFAULT_YAW
):
    global _ENV
    view = (camera, image, hfov_deg, yaw)
    if _ENV is None or (_ENV.camera_kind, _ENV.image, _ENV.drone.camera_hfov_deg, _ENV.yaw) != view:
        from toolkit.sim.env import UavAvoidEnv

        drone = DroneConfig(camera_hfov_deg=hfov_deg)
        _ENV = UavAvoidEnv(camera=camera, image=image, yaw=yaw, drone=drone)
    return _ENV


_LEARNER: dict = {}


def _worker_learner(run: str | None):
    """The learner policy of a DAgger collection, loaded once per worker process."""
    if run is None:
        return None
    if _LEARNER.get("run") != run:
        from toolkit.agents.policy import load_policy

        _LEARNER.update(run=run, policy=load_policy(run))
    return _LEARNER["policy"]


def warm_worker(camera: str) -> None:
    """Import everything and build the worker's env, so that timing excludes start-up."""
    import lerobot.datasets.lerobot_dataset  # noqa: F401

    _worker_env(camera)


def run_block(cfg, block: int, shards: Path, scenes: list[Scene] | None) -> dict:
    """Fly attempts [block * K, (block + 1) * K) of `cfg` (a CollectConfig) into
    `shards/block-XXXXX`."""
    env = _worker_env(cfg.camera, cfg.image, cfg.hfov_deg, cfg.yaw)
    final = shards / f"block-{block:05d}"
    tmp = shards / f"block-{block:05d}.tmp-{os.getpid()}"
    shutil.rmtree(tmp, ignore_errors=True)
    planner, expert = with_margin(
        PlannerConfig(planner=cfg.planner, max_checks=cfg.plan_checks),
        ExpertConfig(velocity_gain=cfg.velocity_gain, slow_radius=cfg.expert_slow),
        cfg.expert_margin,
    )
    ds = None
    rows = []
    start = time.perf_counter()
    for index in range(block * cfg.block_size, (block + 1) * cfg.block_size):
        scene = scene_for(cfg, index, scenes)
        if ds is None:
            ds = create_dataset(tmp / "data", image=cfg.image, hfov_deg=cfg.hfov_deg, yaw=cfg.yaw)
        _, _, noise_seed = episode_seeds(cfg.seed, index)
        result = fly_expert(
            env,
            scene,
            0,  # the expert's seed derives from the scene: one expert per scene
            planner,
            expert,
            add_frame=ds.add_frame,
            action_noise=cfg.action_noise,
            noise_seed=noise_seed,
            learner=_worker_learner(cfg.learner),
            fallback_radius=cfg.fallback_radius,
        )
        keep = result.outcome == "success" or (cfg.keep_failures and result.outcome != "unsolvable")
        if keep:
            with quiet_lerobot():
                ds.save_episode()
        elif ds.has_pending_frames():
            ds.clear_episode_buffer()
        rows.append(
            {
                "index": index,
                "scene": scene.name,
                "outcome": result.outcome,
                "steps": result.steps,
                "recorded": keep,
                "path_length": result.path_length,
                "plan_length": result.plan_length,
                "plan_seconds": result.plan_seconds,
                "return": result.ret,
            }
        )
    recorded = sum(r["recorded"] for r in rows)
    if ds is not None:
        ds.finalize()
    if recorded == 0:
        shutil.rmtree(tmp / "data", ignore_errors=True)
    summary = {
        "block": block,
        "recorded": recorded,
        "frames": sum(r["steps"] for r in rows if r["recorded"]),
        "seconds": time.perf_counter() - start,
        "worker_pid": os.getpid(),
        "episodes": rows,
    }
    tmp.mkdir(parents=True, exist_ok=True)
    (tmp / "block.json").write_text(json.dumps(summary, indent=1))
    shutil.rmtree(final, ignore_errors=True)
    os.replace(tmp, final)  # atomic: a block exists whole or not at all
    return summary
