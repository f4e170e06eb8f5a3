"""`toolkit/UavAvoid-v0`: vision-based quadrotor obstacle avoidance (DESIGN §4)."""

from __future__ import annotations

import math
from typing import Any

import gymnasium as gym
import mujoco
import numpy as np
from gymnasium import spaces

from toolkit.sim.camera import DEFAULT_CAMERA, DEFAULT_IMAGE, ChaseCamera, make_camera
from toolkit.sim.controller import ControllerConfig, VelocityController, YawReference
from toolkit.sim.drone import (
    DEFAULT_YAW,
    FRAME_STACK,
    MAX_SPEED,
    MAX_YAW_ACCEL,
    MAX_YAW_RATE,
    DroneConfig,
    clip_action,
)
from toolkit.sim.env_checks import RENDER_MODES, check_args, check_scene
from toolkit.sim.families import FamilyConfig, sample_scene
from toolkit.sim.reward import flight_terms, paper_reward
from toolkit.sim.scene import Scene
from toolkit.sim.world import build_model, envelope_clearance, start_yaw
from toolkit.utils.errors import ConfigError

STACK = FRAME_STACK
STATE_BOUND = 1e4


class UavAvoidEnv(gym.Env):
    """Fly a quadrotor from a start to a goal through obstacles, seeing only a front camera.

    ## Description
    A 1.2 kg X-quadrotor flies in a MuJoCo world built from a `toolkit-scene/1` spec: a
    ground plane, primitive obstacles, box bounds, a start and a goal sphere. The agent
    commands a world-frame linear velocity at `fps` Hz (10 by default), as in Bai et al.;
    a cascaded controller turns it into rotor thrusts at `control_hz`, and physics runs at
    `physics_hz`. Yaw faces the goal at reset. With `yaw="goal"` (the default) it is held,
    so the camera looks roughly along the course; with `yaw="velocity"` it turns toward
    the commanded horizontal velocity at up to `max_yaw_rate` (speeding up at up to 5
    rad/s^2 and braking onto it), so the camera looks where the drone is told to fly.
    Either way it tilts with the airframe while the drone accelerates.

    ## Action Space
    `Box(-1, 1, (3,), float32)`: the velocity command divided by `max_speed` (3 m/s).
    Out-of-range values are clipped to [-1, 1], and a command whose norm exceeds 1 is
    scaled back to norm 1, so the commanded speed never exceeds `max_speed`. An action of
    the wrong shape or with NaN or infinite entries raises `ValueError`.

    ## Observation Space
    `Dict`:
    - `"image"`: `Box(0, 255, (4, 72, 128), uint8)`, frames oldest first (the first frame
      four times at reset): grayscale, or with `image="depth"` inverse depth 127.5 / z.
    - `"state"`: `Box(-1e4, 1e4, (9,), float32)`: position (3), velocity (3) and goal minus
      position (3), in metres and m/s, world frame whatever the yaw. Normalisation belongs
      to the agent.

    ## Rewards
    The paper's eqs. 2-9: `crash_reward` (-2) on a crash, `goal_reward` (+2) at the goal,
    else `alpha * r1 + beta * r2`: r1 is the step's decrease in distance to the goal (eq.
    4), r2 = 2 cos(angle between goal - position and velocity) (eqs. 5-8). The paper leaves
    alpha and beta open. `alpha = 1`: r1 (at most 0.3 a step) telescopes to the distance
    flown toward the goal, potential-based shaping (Ng et al., 1999) that keeps the optimal
    policy; one crash costs ~7 steps of full-speed progress. `beta = 0.1`: r2 is not
    potential-based and pays for pointing at the goal through an obstacle, so it stays a
    nudge (at most 0.2 a step).
    `info["reward_terms"]` holds r1 and r2 every step, crash or not.

    ## Starting State
    The spec's start position and velocity, level, yawed toward the goal, rotors at hover
    thrust. Without `options={"scene": ...}` a scene is drawn from `family` using the
    env's seeded generator, so `reset(seed=s)` reproduces the scene and the episode.

    ## Episode End
    `terminated` on a crash (any contact of the airframe, ground included, or leaving the
    bounds) or on reaching the goal (distance <= the goal radius). `truncated` after
    `max_episode_steps` steps (300) otherwise.

    ## Info
    `position`, `velocity`, `goal`, `distance_to_goal`, `min_clearance` (from the drone's
    enclosing sphere to the nearest obstacle or the ground, capped at 10 m), `collided`,
    `out_of_bounds`, `success`, `reward_terms={"r1", "r2"}`, `scene` (name), `time` (s),
    `yaw` (the heading the controller holds, rad).

    ## Arguments
    `scene`: a fixed `Scene` for every reset (else one is sampled from `family` with
    `family_config`). `camera`: `"raycast"` (no OpenGL) or `"gl"` (MuJoCo's renderer; set
    MUJOCO_GL=egl before importing mujoco). `yaw`: `"goal"` or `"velocity"` (see
    Description); `max_yaw_rate` in rad/s. `render_mode="rgb_array"` returns a chase view
    for people from `render()`, separate from the observation camera. `drone` and
    `controller` take `DroneConfig` and `ControllerConfig`.
    """

    metadata = {"render_modes": list(RENDER_MODES), "render_fps": 10}

    def __init__(
        self,
        scene: Scene | None = None,
        family: str = "columns",
        family_config: FamilyConfig | None = None,
        camera: str = DEFAULT_CAMERA,
        image: str = DEFAULT_IMAGE,
        yaw: str = DEFAULT_YAW,
        max_yaw_rate: float = MAX_YAW_RATE,
        fps: int = 10,
        control_hz: int = 100,
        physics_hz: int = 400,
        max_speed: float = MAX_SPEED,
        alpha: float = 1.0,
        beta: float = 0.1,
        crash_reward: float = -2.0,
        goal_reward: float = 2.0,
        max_episode_steps: int = 300,
        render_mode: str | None = None,
        drone: DroneConfig | None = None,
        controller: ControllerConfig | None = None,
    ) -> None:
        check_args(
            scene=scene, family=family, camera=camera, yaw=yaw, render_mode=render_mode,
            fps=fps, control_hz=control_hz, physics_hz=physics_hz,
            max_episode_steps=max_episode_steps, max_speed=max_speed, max_yaw_rate=max_yaw_rate,
            alpha=alpha, beta=beta, crash_reward=crash_reward, goal_reward=goal_reward,
        )  # fmt: skip
        self.fixed_scene = scene
        self.family, self.family_config = family, family_config or FamilyConfig()
        self.camera_kind = camera
        self.fps, self.control_hz, self.physics_hz = fps, control_hz, physics_hz
        self.ticks_per_step = control_hz // fps
        self.substeps = physics_hz // control_hz
        self.max_speed = float(max_speed)
        self.yaw, self.max_yaw_rate = yaw, float(max_yaw_rate)
        self._heading = YawReference(self.max_yaw_rate, MAX_YAW_ACCEL, 1.0 / control_hz)
        self.alpha, self.beta = float(alpha), float(beta)
        self.crash_reward, self.goal_reward = float(crash_reward), float(goal_reward)
        self.max_episode_steps = max_episode_steps
        self.render_mode = render_mode
        self.metadata = {**self.metadata, "render_fps": fps}
        self.drone = drone or DroneConfig()
        self.controller = VelocityController(
            self.drone, controller or ControllerConfig(), 1.0 / control_hz, yaw == "velocity"
        )
        h, w = self.drone.image_height, self.drone.image_width
        frames = spaces.Box(0, 255, (STACK, h, w), np.uint8)
        # Loose finite bounds; normalisation is the agent's (max-min on data).
        state = spaces.Box(-STATE_BOUND, STATE_BOUND, (9,), np.float32)
        self.observation_space = spaces.Dict({"image": frames, "state": state})
        self.action_space = spaces.Box(-1.0, 1.0, (3,), np.float32)
        self.camera, self.image = make_camera(camera, h, w, image), image
        self._stack = np.zeros((STACK, h, w), dtype=np.uint8)
        self._viewer: ChaseCamera | None = None
        self.scene: Scene | None = None
        self.model: mujoco.MjModel | None = None
        self.data: mujoco.MjData | None = None

    # -- world ----------------------------------------------------------------------------
    def _load(self, scene: Scene) -> None:
        self.scene = scene
        self.model = build_model(scene, self.drone, 1.0 / self.physics_hz)
        self.data = mujoco.MjData(self.model)
        self.camera.bind(self.model, "front")
        m = self.model
        self._envelope = m.geom("envelope").id
        drone_body = m.body("drone").id
        self._world_geoms = [g for g in range(m.ngeom) if m.geom_bodyid[g] != drone_body]
        self._lo, self._hi = scene.bounds_min, scene.bounds_max
        self._goal = np.asarray(scene.goal_position)
        self._close_viewer()

    def _clearance(self) -> float:
        return envelope_clearance(self.model, self.data, self._envelope, self._world_geoms)

    # -- gymnasium API --------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        options = dict(options or {})
        scene = options.pop("scene", None)
        if options:
            raise ConfigError(f"unknown reset option(s): {', '.join(sorted(options))}")
        check_scene(scene, "options['scene']")
        if scene is None:
            scene = self.fixed_scene
        if scene is None:
            draw = int(self.np_random.integers(2**31 - 1))
            scene = sample_scene(self.family, draw, self.family_config)
        if scene != self.scene:
            self._load(scene)
        m, d = self.model, self.data
        mujoco.mj_resetData(m, d)
        yaw = start_yaw(scene)
        d.qpos[:3] = scene.start_position
        d.qpos[3:7] = (math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2))
        d.qvel[:3] = scene.start_velocity
        d.act[:] = self.drone.mass * 9.81 / 4  # rotors spun up to hover
        d.ctrl[:] = d.act
        mujoco.mj_forward(m, d)
        self.controller.reset(yaw)
        self._heading.reset(yaw)
        self._steps = 0
        self._prev_position = d.qpos[:3].copy()
        frame = self.camera.render(d)
        self._stack[:] = frame
        info = self._info(collided=False, out_of_bounds=False, success=False, r1=0.0, r2=0.0)
        return self._obs(), info

    def step(self, action):
        cmd = self._command(action)
        m, d = self.model, self.data
        if m is None:
            raise RuntimeError("call reset() before step()")
        collided = out_of_bounds = False
        lo, hi = self._lo, self._hi
        heading = self._heading if self.yaw == "velocity" else None
        if heading is not None:
            heading.aim(cmd)
        for _ in range(self.ticks_per_step):
            if heading is not None:
                heading.step()
                self.controller.set_yaw(heading.yaw, heading.rate, heading.accel)
            d.ctrl[:] = self.controller(d.qpos.tolist(), d.qvel.tolist(), cmd)
            mujoco.mj_step(m, d, nstep=self.substeps)
            if d.ncon:  # only the airframe can touch anything: world geoms are static
                collided = True
                break
            x, y, z = d.qpos[:3].tolist()
            if not (lo[0] <= x <= hi[0] and lo[1] <= y <= hi[1] and lo[2] <= z <= hi[2]):
                out_of_bounds = True
                break
        self._steps += 1
        self._stack[:-1] = self._stack[1:]
        self.camera.render(d, out=self._stack[-1])

        position, velocity = d.qpos[:3].copy(), d.qvel[:3].copy()
        distance = float(np.linalg.norm(self._goal - position))
        crashed = collided or out_of_bounds
        success = not crashed and distance <= self.scene.goal_radius
        reward, terms = self._get_rew(position, velocity, crashed, success)
        self._prev_position = position
        terminated = crashed or success
        truncated = not terminated and self._steps >= self.max_episode_steps
        info = self._info(collided, out_of_bounds, success, terms["r1"], terms["r2"])
        return self._obs(), reward, terminated, truncated, info

    def _get_rew(self, position, velocity, crashed: bool, success: bool):
        r1, r2 = flight_terms(self._prev_position, position, velocity, self._goal)
        reward = paper_reward(
            r1, r2, crashed, success, self.alpha, self.beta, self.crash_reward, self.goal_reward
        )
        return float(reward), {"r1": r1, "r2": r2}

    def _command(self, action) -> tuple[float, float, float]:
        vx, vy, vz = (clip_action(action) * self.max_speed).tolist()
        return vx, vy, vz

    def _obs(self) -> dict[str, np.ndarray]:
        d = self.data
        state = np.empty(9, dtype=np.float32)
        state[:3] = d.qpos[:3]
        state[3:6] = d.qvel[:3]
        state[6:] = self._goal - d.qpos[:3]
        return {"image": self._stack.copy(), "state": state}

    def _info(self, collided: bool, out_of_bounds: bool, success: bool, r1: float, r2: float):
        d = self.data
        position = d.qpos[:3].copy()
        return {
            "position": position,
            "velocity": d.qvel[:3].copy(),
            "goal": self._goal.copy(),
            "distance_to_goal": float(np.linalg.norm(self._goal - position)),
            "min_clearance": float(self._clearance()),
            "collided": collided,
            "out_of_bounds": out_of_bounds,
            "success": success,
            "reward_terms": {"r1": r1, "r2": r2},
            "scene": self.scene.name,
            "time": float(d.time),
            "yaw": float(self.controller.yaw),
        }

    def render(self):
        if self.render_mode != "rgb_array" or self.model is None:
            return None
        if self._viewer is None:
            self._viewer = ChaseCamera(self.model, start_yaw(self.scene))
        return self._viewer.render(self.data)

    def _close_viewer(self) -> None:
        if self._viewer is not None:
            self._viewer.close()
            self._viewer = None

    def close(self) -> None:
        self._close_viewer()
        if self.camera is not None:
            self.camera.close()
