"""`make demo` / `toolkit demo`: the pipeline as it stands, at small scale.

1. Sample one scene per family, fly the scripted pilot through each, and write a top-down
   + side trajectory plot per family and a GIF of the drone's camera stream.
2. Collect expert flights (OMPL + tracking) on `columns` into a LeRobot v3 dataset, check
   it, and plot the recorded flights.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from tqdm import tqdm

from toolkit.scripted import LookaheadPilot
from toolkit.sim.draw import plot_scene
from toolkit.sim.env import UavAvoidEnv
from toolkit.sim.families import FAMILIES, sample_scene


def fly(env: UavAvoidEnv, scene, pilot) -> dict:
    """One episode; returns the trajectory, the camera stream and the outcome."""
    obs, info = env.reset(options={"scene": scene})
    pilot.reset()
    positions, frames, ret = [info["position"]], [obs["image"][-1]], 0.0
    terminated = truncated = False
    while not (terminated or truncated):
        obs, reward, terminated, truncated, info = env.step(pilot.act(obs))
        positions.append(info["position"])
        frames.append(obs["image"][-1])
        ret += reward
    outcome = "success" if info["success"] else ("crash" if terminated else "timeout")
    return {
        "positions": np.array(positions),
        "frames": np.array(frames),
        "outcome": outcome,
        "return": ret,
        "steps": len(positions) - 1,
    }


def write_gif(frames: np.ndarray, path: Path, fps: int, scale: int = 3) -> Path:
    import imageio.v3 as iio

    big = frames.repeat(scale, axis=1).repeat(scale, axis=2)
    iio.imwrite(path, big, duration=1000 / fps, loop=0)
    return path


def collect_demo_dataset(out: Path, episodes: int, seed: int, camera: str) -> dict:
    from toolkit.collect.collector import CollectConfig, collect
    from toolkit.datasets.memory import FrameStore
    from toolkit.datasets.tools import validate
    from toolkit.sim.scene import Scene

    root = out / "expert_columns"
    result = collect(
        CollectConfig(episodes=episodes, family="columns", seed=seed, camera=camera), root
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


def run_demo(
    out: str | Path,
    seed: int = 0,
    camera: str = "raycast",
    families=FAMILIES,
    expert_episodes: int = 20,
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
            write_gif(ep["frames"], out / f"{family}_camera.gif", env.fps)
            summary[family] = {k: ep[k] for k in ("outcome", "return", "steps")}
    finally:
        env.close()
    if expert_episodes:
        summary["expert_dataset"] = collect_demo_dataset(out, expert_episodes, seed, camera)
    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    return summary
