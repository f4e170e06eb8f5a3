"""Expert collection throughput, against the env's own step rate, with 1 and 2 workers,
and as Ray tasks on a local 2-CPU Ray instance against the 2-worker process pool.

Blocks are flown exactly as `toolkit collect` flies them (plan, fly, record through
lerobot's writer). The pool is started and warmed before timing, so process start-up,
which a long collection pays once, is not counted.
"""

from __future__ import annotations

import shutil
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context
from pathlib import Path

import numpy as np

from toolkit.collect.collector import CollectConfig
from toolkit.collect.worker import run_block, warm_worker
from toolkit.sim.env import UavAvoidEnv
from toolkit.sim.families import sample_scene


def _env_rate(seconds: float) -> float:
    env = UavAvoidEnv(scene=sample_scene("columns", 0), max_episode_steps=10**9)
    env.reset(seed=0)
    hover = np.zeros(3, np.float32)
    n, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        env.step(hover)
        n += 1
    rate = n / (time.perf_counter() - t0)
    env.close()
    return rate


def _ray_rows(cfg, blocks: int, shards: Path, pool_rate: float, pool_seconds: float) -> list:
    """The same blocks as Ray tasks on a local 2-CPU Ray instance, warmed like the pool."""
    try:
        import ray
    except ImportError:  # a row that says so, never a silently shorter table
        why = "ray not installed: pip install 'uav-toolkit[ray]'"
        return [{"name": "collect/ray_vs_process_pool", "skipped": why, "unit": "ratio"}]
    from concurrent.futures import wait

    from toolkit.utils.backends import RayExecutor

    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        ex = RayExecutor()
        wait([ex.submit(warm_worker, "raycast") for _ in range(2)])
        t0 = time.perf_counter()
        futures = [ex.submit(run_block, cfg, b, shards, None) for b in range(blocks)]
        frames = sum(f.result()["frames"] for f in futures)
        seconds = time.perf_counter() - t0
    finally:
        ray.shutdown()
    return [
        {"name": "collect/frames_ray_2_cpus", "value": frames / seconds, "unit": "frames/s"},
        {
            "name": "collect/ray_vs_process_pool",
            "value": frames / seconds / pool_rate,
            "unit": "ratio",
            "target": 0.9,
        },
        {
            "name": "collect/ray_overhead_per_task",
            "value": 1e3 * (seconds - pool_seconds) / blocks,
            "unit": "ms",
        },
    ]


def noisy_flight_gaps(scenes: int, planner=None) -> np.ndarray:
    """Label disagreement between two expert seeds on off-plan states: those of a noisy
    flight (std 0.3 on the command, a stand-in for a learner's drift) by the default
    expert, labelled by experts whose planner is `planner`."""
    from toolkit.collect.consistency import label_disagreement
    from toolkit.collect.expert import make_expert
    from toolkit.sim.env import UavAvoidEnv
    from toolkit.sim.families import sample_scene

    env, rng, gaps = UavAvoidEnv(), np.random.default_rng(0), []
    for k in range(scenes):
        scene = sample_scene("columns", 500 + k)
        expert = make_expert(scene)
        obs, _ = env.reset(options={"scene": scene})
        states, done = [], False
        while not done:
            states.append(obs["state"])
            a = np.clip(expert.act(obs) + rng.normal(0, 0.3, 3), -1, 1)
            obs, _, terminated, truncated, _ = env.step(a)
            done = terminated or truncated
        gaps.append(label_disagreement(scene, np.array(states), planner=planner))
    env.close()
    return np.concatenate(gaps)


def _label_consistency(scenes: int) -> list[dict]:
    gaps = noisy_flight_gaps(scenes)
    return [
        {
            "name": "collect/label_disagreement_median",
            "value": float(np.median(gaps)),
            "unit": "action",
            "max": 0.05,
        },
        {
            "name": "collect/label_disagreement_p95",
            "value": float(np.percentile(gaps, 95)),
            "unit": "action",
            "max": 0.2,
        },
    ]


def run(quick: bool = False) -> list[dict]:
    blocks = 2 if quick else 6
    cfg = CollectConfig(episodes=blocks * 5, family="columns", block_size=5)
    tmp = Path(tempfile.mkdtemp(prefix="bench_collect_"))
    try:
        env_rate = _env_rate(1.0 if quick else 3.0)
        warm_worker("raycast")
        t0 = time.perf_counter()
        one = [run_block(cfg, b, tmp / "one", None) for b in range(blocks)]
        one_rate = sum(s["frames"] for s in one) / (time.perf_counter() - t0)
        with ProcessPoolExecutor(2, mp_context=get_context("spawn")) as pool:
            list(pool.map(warm_worker, ["raycast"] * 2))
            t0 = time.perf_counter()
            two = list(
                pool.map(
                    run_block,
                    [cfg] * blocks,
                    range(blocks),
                    [tmp / "two"] * blocks,
                    [None] * blocks,
                )
            )
            two_seconds = time.perf_counter() - t0
            two_rate = sum(s["frames"] for s in two) / two_seconds
        ray_rows = _ray_rows(cfg, blocks, tmp / "ray", two_rate, two_seconds)
        rows = [r for s in one for r in s["episodes"]]
        plan_ms = float(np.median([r["plan_seconds"] for r in rows]) * 1e3)
        plan_share = sum(r["plan_seconds"] for r in rows) / sum(s["seconds"] for s in one)
        success = np.mean([r["outcome"] == "success" for r in rows])
        consistency = _label_consistency(4 if quick else 20)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return [
        {"name": "collect/planner_ms_per_episode", "value": plan_ms, "unit": "ms"},
        {"name": "collect/planner_share_of_episode", "value": plan_share, "unit": "ratio"},
        {"name": "collect/env_steps", "value": env_rate, "unit": "steps/s"},
        {"name": "collect/frames_1_worker", "value": one_rate, "unit": "frames/s"},
        {
            "name": "collect/1_worker_vs_env",
            "value": one_rate / env_rate,
            "unit": "ratio",
            "target": 0.8,
        },
        {"name": "collect/frames_2_workers", "value": two_rate, "unit": "frames/s"},
        {
            "name": "collect/2_vs_1_workers",
            "value": two_rate / one_rate,
            "unit": "ratio",
            "target": 1.7,
        },
        {"name": "collect/expert_success", "value": float(success), "unit": "ratio"},
        *consistency,
        *ray_rows,
    ]


if __name__ == "__main__":
    for row in run():
        print(row)
