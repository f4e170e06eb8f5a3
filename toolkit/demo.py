"""`make demo` / `toolkit demo`: the pipeline as it stands, at small scale.

1. Sample one scene per family, fly the scripted pilot through each, and write a top-down
   + side trajectory plot per family and a GIF of the drone's camera stream.
2. Collect expert flights (OMPL + tracking) on `columns` into a LeRobot v3 dataset, check
   it, and plot the recorded flights.
3. Pretrain the CNN-GRU actor on them (BC), warm-start the critic, fine-tune with DDPG,
   evaluate the expert, the obstacle-blind straight line, BC and the fine-tuned policy on
   the train, held-out and moved-start suites, and write a report. Sizes are small so that
   it runs in minutes on a CPU: this is the pipeline check, not a trained policy.
4. Evaluate the shipped policy (`models/`, from probe v34: see its card), the same inside
   `toolkit fence`, and the straight line on the held-out suite, with their trajectory
   figures side by side.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from tqdm import tqdm

from toolkit.collect.scripted import LookaheadPilot
from toolkit.sim.camera import DEFAULT_CAMERA
from toolkit.sim.draw import plot_scene
from toolkit.sim.env import UavAvoidEnv
from toolkit.sim.families import FAMILIES, sample_scene
from toolkit.sim.rollout import run_episode
from toolkit.utils.errors import require_int
from toolkit.utils.plotting import write_gif


def fly(env: UavAvoidEnv, scene, pilot) -> dict:
    """One episode; returns the trajectory, the camera stream and the outcome."""
    ep = run_episode(env, pilot, scene, video=lambda obs, _: obs["image"][-1])
    return {
        "positions": ep.positions,
        "frames": np.array(ep.frames),
        "outcome": ep.outcome,
        "return": ep.ret,
        "steps": ep.steps,
    }


def collect_demo_dataset(out: Path, episodes: int, seed: int, camera: str) -> dict:
    from toolkit.collect.collector import CollectConfig, collect
    from toolkit.datasets.memory import FrameStore
    from toolkit.datasets.tools import validate
    from toolkit.sim.scene import Scene

    root = out / "expert_columns"
    result = collect(
        CollectConfig(
            episodes=episodes, family="columns", seed=seed, camera=camera, action_noise=0.15
        ),
        root,
    )
    validate(root)
    store = FrameStore.load(root)
    for e in range(min(3, store.num_episodes)):
        sl = store.episode(e)
        scene = Scene.loads(store.scenes[e])
        plot_scene(
            scene,
            out / f"expert_{e}.png",
            [store.states[sl, :3]],
            ["success"],
            title=f"{scene.name}: recorded expert flight ({sl.stop - sl.start} steps)",
        )
    return {"root": str(root), **result}


@dataclass(frozen=True)
class DemoSizes:
    expert_episodes: int = 20
    bc_steps: int = 300
    warmstart_steps: int = 200
    finetune_steps: int = 300
    eval_episodes: int = 2  # per suite row
    workers: int = 2  # evaluation processes
    max_episode_steps: int = 300
    shipped_episodes: int = 5  # per held-out row, for the shipped policy and straight; 0 skips

    def __post_init__(self) -> None:
        for name in ("expert_episodes", "bc_steps", "shipped_episodes"):
            require_int(self, name, 0)
        for name in ("warmstart_steps", "finetune_steps", "eval_episodes", "workers"):
            require_int(self, name, 1)
        require_int(self, "max_episode_steps", 1)

    @property
    def trains(self) -> bool:
        return self.bc_steps > 0 and self.expert_episodes > 1


def train_and_evaluate(
    out: Path, dataset: Path, sizes: DemoSizes, seed: int, camera: str = DEFAULT_CAMERA
) -> dict:
    from toolkit.agents.bc import BCConfig, pretrain
    from toolkit.agents.configuration import NetworkConfig
    from toolkit.agents.ddpg import DDPGConfig
    from toolkit.agents.online import OnlineConfig, finetune
    from toolkit.agents.warmstart import WarmstartConfig, warmstart
    from toolkit.eval.report import report
    from toolkit.eval.runner import EvalConfig, evaluate

    bc, ws, ft = out / "bc", out / "warmstart", out / "finetune"
    bc_cfg = BCConfig(
        steps=sizes.bc_steps, batch_size=32, eval_every=max(sizes.bc_steps // 5, 1), seed=seed
    )
    pretrain(dataset, bc, bc_cfg, NetworkConfig())
    ws_cfg = WarmstartConfig(
        steps=sizes.warmstart_steps, seed=seed, eval_every=max(sizes.warmstart_steps // 4, 1)
    )
    calib = warmstart(dataset, bc, ws, ws_cfg)
    online = OnlineConfig(
        env_steps=sizes.finetune_steps,
        eval_every=max(sizes.finetune_steps // 2, 1),
        eval_episodes=sizes.eval_episodes,
        actor_warmup=sizes.finetune_steps // 3,
        seed=seed,
        ddpg=DDPGConfig(batch_size=64, bc_weight=0.4),
        max_episode_steps=sizes.max_episode_steps,
        camera=camera,
    )
    tuned = finetune(ws, dataset, ft, online)
    evals = []
    policies = (
        ("expert", "expert"),
        ("straight", "straight"),
        ("bc", str(bc)),
        ("finetune", str(ft)),
    )
    for name, policy in policies:
        for suite in ("train", "heldout", "moved-start"):
            d = out / f"eval_{name}_{suite}"
            cfg = EvalConfig(
                policy=policy,
                suite=suite,
                episodes=sizes.eval_episodes,
                workers=sizes.workers,
                max_episode_steps=sizes.max_episode_steps,
                camera=camera,
            )
            evaluate(cfg, d)
            evals.append(d)
    path = report([*evals, bc, ws, ft], out / "report")
    return {
        "report": str(path),
        "calibration_error": calib["calibration_error"],
        "finetune_eval_success": tuned["final_eval_success"],
    }


SHIPPED = Path(__file__).resolve().parents[1] / "models" / "uav-cnn-gru-cylinders"


def shipped_vs_straight(out: Path, sizes: DemoSizes, model: Path = SHIPPED) -> dict | None:
    """The shipped policy, the same inside `toolkit fence` (as its card recommends) and the
    straight line on the same held-out scenes; one PNG per row with their trajectory
    figures side by side, in that order."""
    import imageio.v3 as iio

    from toolkit.agents.ensemble import make_fenced
    from toolkit.eval.runner import EvalConfig, evaluate

    if not (model / "actor.safetensors").exists() or not sizes.shipped_episodes:
        return None
    where = out / "shipped_vs_straight"
    fenced = make_fenced(model, where / "fenced-run")
    rates, names = {}, ("shipped", "fenced", "straight")
    for name, policy in zip(names, (str(model), str(fenced), "straight"), strict=True):
        cfg = EvalConfig(
            policy=policy,
            suite="heldout",
            episodes=sizes.shipped_episodes,
            workers=sizes.workers,
            max_episode_steps=sizes.max_episode_steps,
            videos=False,
        )
        report = evaluate(cfg, where / name)
        rates[name] = {row: s["success_rate"] for row, s in report["suites"].items()}
    figures = []
    for png in sorted((where / "shipped").glob("trajectories_heldout_*_0.png")):
        panels = [iio.imread(where / name / png.name) for name in names]
        h = max(x.shape[0] for x in panels)
        pad = [np.pad(x, ((0, h - x.shape[0]), (0, 0), (0, 0)), constant_values=255)
               for x in panels]  # fmt: skip
        path = out / png.name.replace("trajectories_", "shipped_vs_straight_")
        iio.imwrite(path, np.concatenate(pad, axis=1))
        figures.append(str(path))
    return {"model": str(model), "success": rates, "figures": figures}


def run_demo(
    out: str | Path,
    seed: int = 0,
    camera: str = DEFAULT_CAMERA,
    families=FAMILIES,
    sizes: DemoSizes | None = None,
) -> dict:
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    env = UavAvoidEnv(camera=camera)
    summary = {}
    try:
        for family in tqdm(families, desc="demo flights", unit="scene"):
            scene = sample_scene(family, seed)
            scene.save(out / f"{scene.name}.json")
            ep = fly(env, scene, LookaheadPilot(scene))
            plot_scene(
                scene,
                out / f"{family}_trajectory.png",
                [ep["positions"]],
                [ep["outcome"]],
                title=f"{scene.name}: scripted pilot, {ep['outcome']} in {ep['steps']} steps",
            )
            write_gif(ep["frames"], out / f"{family}_camera.gif", env.fps, scale=3)
            summary[family] = {k: ep[k] for k in ("outcome", "return", "steps")}
    finally:
        env.close()
    sizes = sizes or DemoSizes()
    if sizes.expert_episodes:
        summary["expert_dataset"] = collect_demo_dataset(out, sizes.expert_episodes, seed, camera)
    if sizes.trains:
        summary["pipeline"] = train_and_evaluate(
            out, Path(summary["expert_dataset"]["root"]), sizes, seed, camera
        )
    shipped = shipped_vs_straight(out, sizes)
    if shipped:
        summary["shipped"] = shipped
    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    return summary
