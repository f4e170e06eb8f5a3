"""`toolkit eval`: roll a policy (a run directory, or the OMPL expert) out over a suite.

Episodes fan out over processes, one env each; every episode's scene is fixed by the suite,
so results do not depend on `--workers`. Writes `results.json` (DESIGN §6), trajectory
figures like the paper's Figs. 6-8, and a GIF per row with the camera beside a chase view.
"""

from __future__ import annotations

import json
from concurrent.futures import as_completed
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from toolkit.backends import check_backend, make_executor
from toolkit.eval.metrics import summarize
from toolkit.eval.suites import scene_dir_rows, suite_rows
from toolkit.sim.scene import Scene


@dataclass(frozen=True)
class EvalConfig:
    policy: str  # a run directory, or "expert"
    episodes: int
    suite: str | None = None
    scenes: str | None = None
    workers: int = 1
    camera: str = "raycast"
    max_episode_steps: int = 300
    videos: bool = True
    backend: str = "local"  # or "ray": each episode is a Ray task
    ray_address: str | None = None  # join this cluster; None starts a local Ray

    def __post_init__(self) -> None:
        check_backend(self.backend, self.ray_address)
        if (self.suite is None) == (self.scenes is None):
            raise ValueError("give exactly one of --suite or --scenes")
        if not isinstance(self.episodes, int) or self.episodes <= 0:
            raise ValueError(f"--episodes must be a positive integer, got {self.episodes!r}")
        if not isinstance(self.workers, int) or self.workers <= 0:
            raise ValueError(f"--workers must be a positive integer, got {self.workers!r}")
        if self.policy != "expert":
            from toolkit.agents.checkpoint import read_config

            read_config(Path(self.policy))  # a missing or broken run fails here, in one line


class ExpertPolicy:
    """The OMPL expert behind the policy interface; it plans when told the scene."""

    def reset(self, scene: Scene) -> None:
        from toolkit.collect.expert import make_expert

        self.pilot = make_expert(scene, seed=0)
        if self.pilot is not None:
            self.pilot.reset()

    def act(self, obs: dict) -> np.ndarray:
        return np.zeros(3, np.float32) if self.pilot is None else self.pilot.act(obs)


class RunPolicy:
    def __init__(self, run: str) -> None:
        from toolkit.agents import load_policy

        self.policy = load_policy(run)

    def reset(self, scene: Scene) -> None:
        self.policy.reset()

    def act(self, obs: dict) -> np.ndarray:
        return self.policy.act(obs)


def expert_path_length(scene: Scene) -> float:
    """The planned expert path's length, the reference for SPL (0 if unsolvable)."""
    from toolkit.collect.planner import PlannerConfig, plan_path

    path = plan_path(scene, PlannerConfig(), seed=0)
    return 0.0 if path is None else float(np.linalg.norm(np.diff(path, axis=0), axis=1).sum())


_WORKER: dict = {}


def _worker(cfg: EvalConfig):
    # One env and policy per process, rebuilt when another evaluation asks for different ones.
    weights = Path(cfg.policy) / "actor.safetensors"
    stamp = weights.stat().st_mtime_ns if cfg.policy != "expert" and weights.exists() else None
    key = (cfg.policy, stamp, cfg.camera, cfg.max_episode_steps)
    if _WORKER.get("key") != key:
        from toolkit.sim.env import UavAvoidEnv

        if "env" in _WORKER:
            _WORKER["env"].close()
        _WORKER["key"] = key
        _WORKER["env"] = UavAvoidEnv(
            camera=cfg.camera, max_episode_steps=cfg.max_episode_steps, render_mode="rgb_array"
        )
        _WORKER["policy"] = ExpertPolicy() if cfg.policy == "expert" else RunPolicy(cfg.policy)
    return _WORKER["env"], _WORKER["policy"]


def run_episode(cfg: EvalConfig, row: str, index: int, scene: Scene, video: bool) -> dict:
    env, policy = _worker(cfg)
    obs, info = env.reset(options={"scene": scene})
    policy.reset(scene)
    positions = [info["position"]]
    min_clear, ret, steps = info["min_clearance"], 0.0, 0
    frames = []
    terminated = truncated = False
    while not (terminated or truncated):
        if video:
            frames.append(_video_frame(obs["image"][-1], env.render()))
        obs, reward, terminated, truncated, info = env.step(policy.act(obs))
        positions.append(info["position"])
        min_clear = min(min_clear, info["min_clearance"])
        ret += reward
        steps += 1
    positions = np.array(positions)
    success = bool(info["success"])
    return {
        "row": row,
        "index": index,
        "scene": scene.name,
        "success": success,
        "collision": bool(info["collided"] or info["out_of_bounds"]),
        "timeout": bool(truncated and not terminated),
        "steps": steps,
        "path_length": float(np.linalg.norm(np.diff(positions, axis=0), axis=1).sum()),
        "expert_path_length": expert_path_length(scene),
        "time_to_goal": steps / env.fps if success else None,
        "min_clearance": float(min_clear),
        "return": float(ret),
        "trajectory": positions.round(3).tolist(),
        "frames": np.array(frames) if video else None,
    }


def _video_frame(camera: np.ndarray, view: np.ndarray) -> np.ndarray:
    """The drone's camera (3x, gray) beside the external chase view, one RGB image."""
    cam = np.repeat(np.repeat(camera, 3, 0), 3, 1)
    h = max(cam.shape[0], view.shape[0])
    canvas = np.zeros((h, cam.shape[1] + view.shape[1], 3), np.uint8)
    canvas[: cam.shape[0], : cam.shape[1]] = cam[..., None]
    canvas[: view.shape[0], cam.shape[1] :] = view
    return canvas


def _task(args):
    return run_episode(*args)


def evaluate(cfg: EvalConfig, out: str | Path, progress: bool = True) -> dict:
    from tqdm import tqdm

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    rows = (
        suite_rows(cfg.suite, cfg.episodes)
        if cfg.suite
        else scene_dir_rows(cfg.scenes, cfg.episodes)
    )
    tasks = [
        (cfg, row, i, scene, cfg.videos and i == 0)
        for row, scenes in rows.items()
        for i, scene in enumerate(scenes)
    ]
    results = []
    pool, _ = make_executor(cfg.backend, cfg.workers, cfg.ray_address)  # fails first
    bar = tqdm(
        total=len(tasks), desc=f"eval {Path(cfg.policy).name}", unit="ep", disable=not progress
    )
    if pool is None:
        for t in tasks:
            results.append(_task(t))
            bar.update(1)
    else:
        try:
            futures = [pool.submit(_task, t) for t in tasks]
            for _ in as_completed(futures):
                bar.update(1)
            results = [f.result() for f in futures]  # task order, whatever finished first
        finally:
            pool.shutdown()
    bar.close()
    for r in results:
        frames = r.pop("frames")
        if frames is not None and len(frames):
            write_gif(frames, out / f"video_{r['row'].replace('/', '_')}.gif")
    suites = {row: summarize([r for r in results if r["row"] == row]) for row in rows}
    report = {
        "policy": cfg.policy,
        # What decides the numbers; where they ran (workers, backend) does not.
        "config": {
            k: v for k, v in asdict(cfg).items() if k not in ("workers", "backend", "ray_address")
        },
        "suites": suites,
        "episodes": [{k: v for k, v in r.items() if k != "trajectory"} for r in results],
    }
    (out / "results.json").write_text(json.dumps(report, indent=2))
    (out / "trajectories.json").write_text(
        json.dumps({f"{r['row']}#{r['index']}": r["trajectory"] for r in results})
    )
    plot_trajectories(rows, results, out)
    return report


def write_gif(frames: np.ndarray, path: Path, fps: int = 10) -> None:
    import imageio.v3 as iio

    iio.imwrite(path, frames, duration=1000 / fps, loop=0)


def outcome(r: dict) -> str:
    return "success" if r["success"] else ("crash" if r["collision"] else "timeout")


def plot_trajectories(
    rows: dict[str, list[Scene]], results: list[dict], out: Path, per_row: int = 3
) -> list[Path]:
    """Scenes that share their obstacles (moved-start, a user's single scene) get every
    episode on one figure; otherwise the first few scenes of a row get one figure each."""
    from toolkit.sim.draw import plot_scene

    paths = []
    for row, scenes in rows.items():
        mine = sorted((r for r in results if r["row"] == row), key=lambda r: r["index"])
        tag = row.replace("/", "_")
        if len({s.obstacles for s in scenes}) == 1:
            paths.append(
                plot_scene(
                    scenes[0],
                    out / f"trajectories_{tag}.png",
                    [np.array(r["trajectory"]) for r in mine],
                    [outcome(r) for r in mine],
                    title=f"{row}: {sum(r['success'] for r in mine)}/{len(mine)} reached the goal",
                )
            )
        else:
            for r in mine[:per_row]:
                paths.append(
                    plot_scene(
                        scenes[r["index"]],
                        out / f"trajectories_{tag}_{r['index']}.png",
                        [np.array(r["trajectory"])],
                        [outcome(r)],
                        title=f"{row} #{r['index']} ({r['scene']}): {outcome(r)}",
                    )
                )
    return paths
