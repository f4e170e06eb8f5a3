"""`toolkit eval`: roll a policy (a run directory, or the OMPL expert) out over a suite.

Episodes fan out over processes, one env each; every episode's scene is fixed by the suite
and every rollout acts on one torch thread, so results do not depend on `--workers`. Writes
`results.json` (DESIGN §6), trajectory figures like the paper's Figs. 6-8, and a GIF per
row with the camera beside a chase view.
"""

from __future__ import annotations

import json
from concurrent.futures import as_completed
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from toolkit.eval.labels import LabelRecorder
from toolkit.eval.metrics import failure, summarize
from toolkit.eval.suites import scene_dir_rows, suite_rows
from toolkit.sim.camera import DEFAULT_CAMERA, DEFAULT_IMAGE
from toolkit.sim.drone import DEFAULT_HFOV, DEFAULT_YAW, PLAN_MARGIN, DroneConfig
from toolkit.sim.rollout import StraightPolicy, outcome, run_episode
from toolkit.sim.scene import Scene
from toolkit.utils import backends
from toolkit.utils.backends import DEFAULT_BACKEND, check_backend
from toolkit.utils.errors import ConfigError, require_int
from toolkit.utils.plotting import write_gif

BASELINES = ("expert", "straight")  # built-in policies `--policy` accepts besides a run


@dataclass(frozen=True)
class EvalConfig:
    policy: str  # a run directory, or one of BASELINES
    episodes: int
    suite: str | None = None
    scenes: str | None = None
    workers: int = 1
    camera: str = DEFAULT_CAMERA
    max_episode_steps: int = 300
    videos: bool = True
    expert_margin: float = PLAN_MARGIN  # m, the expert's (expert.with_margin)
    velocity_gain: float = 0.5  # the expert's velocity-error term (ExpertConfig's)
    # The expert's label at every state the policy visits, beside the policy's action
    # (labels.json): where and by how much the policy disagrees with its teacher.
    expert_labels: bool = False
    backend: str = DEFAULT_BACKEND  # or "ray": each episode is a Ray task
    ray_address: str | None = None  # join this cluster; None starts a local Ray

    def __post_init__(self) -> None:
        check_backend(self.backend, self.ray_address)
        if (self.suite is None) == (self.scenes is None):
            raise ConfigError("give exactly one of --suite or --scenes")
        for name in ("episodes", "workers", "max_episode_steps"):
            require_int(self, name, 1)
        if self.policy == "expert" or self.expert_labels:
            ExpertPolicy(1.0, self.expert_margin, self.velocity_gain)  # it checks them
        if self.policy not in BASELINES:
            from toolkit.agents.checkpoint import read_config

            read_config(Path(self.policy))  # a missing or broken run fails here, in one line


class ExpertPolicy:
    """The OMPL expert behind the policy interface; it plans when told the scene."""

    def __init__(
        self, max_speed: float, margin: float = PLAN_MARGIN, velocity_gain: float = 0.5
    ) -> None:
        from toolkit.collect.expert import ExpertConfig, with_margin
        from toolkit.collect.planner import PlannerConfig

        self.max_speed = max_speed
        expert = ExpertConfig(velocity_gain=velocity_gain)
        self.planner, self.expert = with_margin(PlannerConfig(), expert, margin)

    def reset(self, scene: Scene) -> None:
        from toolkit.collect.expert import make_expert

        self.pilot = make_expert(scene, 0, self.planner, self.expert, self.max_speed)

    def act(self, obs: dict) -> np.ndarray:
        return np.zeros(3, np.float32) if self.pilot is None else self.pilot.act(obs)


def policy_view(name: str) -> tuple[str, float, str]:
    """A policy's (image, field of view, yaw), as its run records them; baselines don't look."""
    if name in BASELINES:
        return DEFAULT_IMAGE, DEFAULT_HFOV, DEFAULT_YAW
    from toolkit.agents.checkpoint import read_config, run_hfov, run_image, run_yaw

    config = read_config(Path(name))
    return run_image(config), run_hfov(config), run_yaw(config)


def make_policy(
    name: str, max_speed: float, expert_margin: float = PLAN_MARGIN, velocity_gain: float = 0.5
):
    """A run directory, or one of the built-in `BASELINES`."""
    if name == "expert":
        return ExpertPolicy(max_speed, expert_margin, velocity_gain)
    if name == "straight":
        return StraightPolicy()
    from toolkit.agents import load_policy

    return load_policy(name)


def shortest_length(scene: Scene) -> float:
    """The SPL reference: the expert's global plan up to where it enters the goal region
    (an episode ends there), 0 if unsolvable."""
    from toolkit.collect.expert import global_plan
    from toolkit.collect.planner import densify

    plan = global_plan(scene)
    if plan is None:
        return 0.0
    dense = densify(plan, 0.02)
    inside = np.linalg.norm(dense - np.asarray(scene.goal_position), axis=1) <= scene.goal_radius
    stop = int(np.argmax(inside)) if inside.any() else len(dense) - 1
    return float(np.linalg.norm(np.diff(dense[: stop + 1], axis=0), axis=1).sum())


_WORKER: dict = {}


def _worker(cfg: EvalConfig):
    # One env and policy per process, rebuilt when another evaluation asks for different ones.
    weights = Path(cfg.policy) / "actor.safetensors"
    stamp = weights.stat().st_mtime_ns if weights.exists() else None
    key = (cfg.policy, stamp, cfg.camera, cfg.max_episode_steps, cfg.expert_margin,
           cfg.velocity_gain)  # fmt: skip
    if _WORKER.get("key") != key:
        from toolkit.sim.env import UavAvoidEnv

        if "env" in _WORKER:
            _WORKER["env"].close()
        image, hfov, yaw = policy_view(cfg.policy)
        _WORKER["key"] = key
        _WORKER["env"] = UavAvoidEnv(
            camera=cfg.camera,
            image=image,
            yaw=yaw,  # the policy flies as it was trained
            drone=DroneConfig(camera_hfov_deg=hfov),
            max_episode_steps=cfg.max_episode_steps,
            render_mode="rgb_array",
        )
        speed = _WORKER["env"].max_speed
        _WORKER["policy"] = make_policy(cfg.policy, speed, cfg.expert_margin, cfg.velocity_gain)
        teacher = ExpertPolicy(speed, cfg.expert_margin, cfg.velocity_gain)
        _WORKER["labels"] = LabelRecorder(teacher)
    return _WORKER["env"], _WORKER["policy"]


def eval_episode(cfg: EvalConfig, row: str, index: int, scene: Scene, video: bool) -> dict:
    env, policy = _worker(cfg)
    recorder = _WORKER["labels"] if cfg.expert_labels else None
    if recorder is not None:
        recorder.reset(scene)
    ep = run_episode(
        env,
        policy,
        scene,
        on_step=None if recorder is None else recorder.on_step,
        video=(lambda obs, e: _video_frame(obs["image"][-1], e.render())) if video else None,
    )
    record = {
        "row": row,
        "index": index,
        "scene": scene.name,
        "success": ep.success,
        "collision": ep.collided,
        "out_of_bounds": ep.out_of_bounds,
        "timeout": ep.truncated,
        "steps": ep.steps,
        "path_length": ep.path_length,
        "expert_path_length": shortest_length(scene),
        "time_to_goal": ep.steps / env.fps if ep.success else None,
        "min_clearance": ep.min_clearance,
        "return": ep.ret,
        "trajectory": ep.positions.round(3).tolist(),
        "frames": np.array(ep.frames) if video else None,
        **({} if recorder is None else recorder.record()),
    }
    record["failure"] = failure(record, ep.positions[-1], scene.bounds_min, scene.bounds_max)
    return record


def _video_frame(camera: np.ndarray, view: np.ndarray) -> np.ndarray:
    """The drone's camera (3x, gray) beside the external chase view, one RGB image."""
    cam = np.repeat(np.repeat(camera, 3, 0), 3, 1)
    h = max(cam.shape[0], view.shape[0])
    canvas = np.zeros((h, cam.shape[1] + view.shape[1], 3), np.uint8)
    canvas[: cam.shape[0], : cam.shape[1]] = cam[..., None]
    canvas[: view.shape[0], cam.shape[1] :] = view
    return canvas


def _task(args):
    return eval_episode(*args)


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
    pool, _ = backends.make_executor(cfg.backend, cfg.workers, cfg.ray_address)  # fails first
    bar = tqdm(
        total=len(tasks), desc=f"eval {Path(cfg.policy).name}", unit="ep", disable=not progress
    )
    if pool is None:
        with backends.rollouts_in_process():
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
        "view": dict(zip(("image", "hfov_deg", "yaw"), policy_view(cfg.policy), strict=True)),
        # What decides the numbers; where they ran (workers, backend) does not.
        "config": {
            k: v for k, v in asdict(cfg).items() if k not in ("workers", "backend", "ray_address")
        },
        "suites": suites,
        "episodes": [
            {k: v for k, v in r.items() if k not in ("trajectory", "labels")} for r in results
        ],
    }
    (out / "results.json").write_text(json.dumps(report, indent=2))
    for name, key in (("trajectories", "trajectory"), ("labels", "labels")):
        if key in results[0]:
            named = {f"{r['row']}#{r['index']}": r[key] for r in results}
            (out / f"{name}.json").write_text(json.dumps(named))
    plot_trajectories(rows, results, out)
    return report


def row_outcome(r: dict) -> str:
    return outcome(r["success"], r["collision"])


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
                    [row_outcome(r) for r in mine],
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
                        [row_outcome(r)],
                        title=f"{row} #{r['index']} ({r['scene']}): {row_outcome(r)}",
                    )
                )
    return paths
