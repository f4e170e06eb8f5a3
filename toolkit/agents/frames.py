"""The frame an actor reads its state and writes its action in (`NetworkConfig.frame`).

- "world": as the env gives them (the paper's).
- "velocity": the horizontal parts of the velocity, of goal - position and of the action
  turned about the vertical so that x points along the horizontal velocity (pulled toward
  the goal, so a drone at rest faces it). The position stays the world's: it says where
  the flight volume's faces are. With the env's `yaw="velocity"` the camera turns toward
  the commanded velocity, so this frame is close to the camera's: an obstacle left in the
  picture is to the left in the state and the action too, at any heading. A world-frame
  actor has to learn that rotation itself (probe v53).

The frame is a function of the state alone, so datasets keep the world's numbers and a
run turns them on load (`store_in_frame`) and at each step (`Policy`).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from toolkit.utils.errors import ConfigError

FRAMES = ("world", "velocity")
GOAL_PULL = 0.3  # m/s of goal direction added to the velocity: at rest the frame faces the goal


def headings(states: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(cos, sin) of the velocity frame's x axis for states (..., 9)."""
    s = np.asarray(states, np.float64)
    goal = s[..., 6:8]
    gn = np.linalg.norm(goal, axis=-1, keepdims=True)
    h = s[..., 3:5] + GOAL_PULL * goal / np.maximum(gn, 1e-9)
    n = np.linalg.norm(h, axis=-1)
    still = n < 1e-9
    n = np.where(still, 1.0, n)
    return np.where(still, 1.0, h[..., 0] / n), np.where(still, 0.0, h[..., 1] / n)


def _turned(
    x: np.ndarray, parts: tuple[int, ...], heading: tuple[np.ndarray, np.ndarray], sign: float
) -> np.ndarray:
    """`x` with the xy pairs starting at `parts` turned by -angle (sign 1: world -> frame)
    or +angle (sign -1), for `heading` = (cos, sin)."""
    c, s = heading
    out = np.array(x, dtype=np.float64, copy=True)
    for i in parts:
        px, py = out[..., i].copy(), out[..., i + 1]
        out[..., i] = c * px + sign * s * py
        out[..., i + 1] = c * py - sign * s * px
    return out.astype(np.float32)


STATE_PAIRS = (3, 6)  # velocity and goal - position; the position stays the world's


def states_in_frame(states: np.ndarray) -> np.ndarray:
    """States (..., 9) with velocity and goal - position in the velocity frame."""
    return _turned(states, STATE_PAIRS, headings(states), 1.0)


def actions_in_frame(actions: np.ndarray, states: np.ndarray) -> np.ndarray:
    """World actions (..., 3) in the velocity frame of their states."""
    return _turned(actions, (0,), headings(states), 1.0)


def actions_to_world(actions: np.ndarray, states: np.ndarray) -> np.ndarray:
    """Velocity-frame actions (..., 3) back in the world frame, for their world states."""
    return _turned(actions, (0,), headings(states), -1.0)


def store_in_frame(store, frame: str):
    """A `FrameStore` with its states and both actions in `frame` (the same store for
    "world"); the frames, rewards and episodes are shared."""
    if frame == "world":
        return store
    heading = headings(store.states)  # once for the three
    return replace(
        store,
        states=_turned(store.states, STATE_PAIRS, heading, 1.0),
        actions=_turned(store.actions, (0,), heading, 1.0),
        expert_actions=_turned(store.expert_actions, (0,), heading, 1.0),
    )


def require_world(frame: str, run, command: str) -> None:
    """DDPG's replay and critic read world-frame states and actions: refuse other runs."""
    if frame != "world":
        raise ConfigError(
            f"{command}: {run} reads its state in the {frame} frame; DDPG takes world-frame "
            "actors only"
        )
