"""The paper's reward, eqs. 2-9 (Bai et al., "UAV flight control method based on deep
reinforcement learning")."""

from __future__ import annotations

import math
from collections.abc import Sequence


def flight_terms(
    prev_position: Sequence[float],
    position: Sequence[float],
    velocity: Sequence[float],
    goal: Sequence[float],
) -> tuple[float, float]:
    """r1 (eq. 4): the decrease in distance to the goal since the previous step.
    r2 (eqs. 5-8): 2 cos(theta), theta the angle between goal - position and velocity;
    0 while the drone is still (the angle is undefined there)."""
    d_prev = math.dist(prev_position, goal)
    d_now = math.dist(position, goal)
    r1 = d_prev - d_now
    s = [g - p for g, p in zip(goal, position, strict=True)]
    s_norm, v_norm = math.hypot(*s), math.hypot(*velocity)
    if s_norm < 1e-9 or v_norm < 1e-6:
        return r1, 0.0
    cos = sum(a * b for a, b in zip(s, velocity, strict=True)) / (s_norm * v_norm)
    return r1, 2.0 * max(-1.0, min(1.0, cos))


def paper_reward(
    r1: float,
    r2: float,
    crashed: bool,
    reached: bool,
    alpha: float,
    beta: float,
    crash_reward: float = -2.0,
    goal_reward: float = 2.0,
) -> float:
    """Eq. 2 on a crash, eq. 3 at the goal, eq. 9 otherwise. A crash outranks the goal."""
    if crashed:
        return crash_reward
    if reached:
        return goal_reward
    return alpha * r1 + beta * r2
