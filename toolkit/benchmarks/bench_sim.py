"""Simulation throughput: physics, both cameras and the env, measured in one run.

The env's ideal step rate is 1 / (render time + sub-steps / physics rate), both measured
here; env / ideal shows what the control loop, reward and bookkeeping cost on top.
Each figure is the median of interleaved repeats, so a noisy neighbour hits all alike.
"""

from __future__ import annotations

import statistics
import time

import mujoco
import numpy as np

from toolkit.sim.env import UavAvoidEnv
from toolkit.sim.families import sample_scene


def _rate(fn, seconds: float) -> float:
    """Calls per second of fn over about `seconds`."""
    fn()
    n, t0 = 0, time.perf_counter()
    while True:
        fn()
        n += 1
        dt = time.perf_counter() - t0
        if dt >= seconds:
            return n / dt


def run(quick: bool = False) -> list[dict]:
    repeats, window = (3, 0.15) if quick else (7, 0.5)
    scene = sample_scene("columns", 0)
    envs = {
        cam: UavAvoidEnv(scene=scene, camera=cam, max_episode_steps=10**9)
        for cam in ("gl", "raycast")
    }
    for env in envs.values():
        env.reset(seed=0)
    hover = np.zeros(3, dtype=np.float32)
    ref = envs["raycast"]
    substeps = ref.ticks_per_step * ref.substeps
    m, d = ref.model, mujoco.MjData(ref.model)
    d.qpos[:] = ref.data.qpos
    d.act[:] = d.ctrl[:] = ref.data.ctrl

    def physics():
        mujoco.mj_step(m, d, nstep=substeps)

    def env_step(env):
        def f():
            env.step(hover)

        return f

    samples: dict[str, list[float]] = {
        k: [] for k in ("physics", "gl", "raycast", "env_gl", "env_raycast")
    }
    for _ in range(repeats):
        d.qpos[:] = ref.data.qpos
        d.qvel[:] = 0
        samples["physics"].append(_rate(physics, window) * substeps)
        for cam, env in envs.items():
            samples[cam].append(_rate(lambda env=env: env.camera.render(env.data), window))
            samples[f"env_{cam}"].append(_rate(env_step(env), window))
    for env in envs.values():
        env.close()
    med = {k: statistics.median(v) for k, v in samples.items()}

    rows = [{"name": "sim/physics", "value": med["physics"], "unit": "steps/s"}]
    for cam in ("gl", "raycast"):
        rows.append({"name": f"sim/render_{cam}", "value": med[cam], "unit": "frames/s"})
    for cam in ("gl", "raycast"):
        ideal = 1.0 / (1.0 / med[cam] + substeps / med["physics"])
        rows.append({"name": f"sim/env_{cam}", "value": med[f"env_{cam}"], "unit": "steps/s"})
        rows.append(
            {
                "name": f"sim/env_{cam}_vs_ideal",
                "value": med[f"env_{cam}"] / ideal,
                "unit": "ratio",
                "target": 0.85,
            }
        )
    rows.append(
        {
            "name": "sim/raycast_vs_gl",
            "value": med["raycast"] / med["gl"],
            "unit": "ratio",
            "target": 2.0,
        }
    )
    return rows


if __name__ == "__main__":
    for row in run():
        print(row)
