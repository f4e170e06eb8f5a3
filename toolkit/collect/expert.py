"""The expert of record: a consistent OMPL plan follower whose label is a function of state.

One global plan per scene: the shortest of `candidates` OMPL solutions, each shortened
by string pulling and pulled taut (the locally shortest path of its side, so that plans
from two seeds agree wherever they take the same sides), with seeds derived from the
scene itself. Planning stops on a budget of validity checks, so the plan (and every
label) is the same in any process and on a loaded machine.

The command at a state (position p, velocity v) is a pure function of that state and
the scene: aim at the farthest point of the plan, up to `lookahead` metres ahead of the
point nearest p, that p can see with `sight_margin` to spare; fly there at `speed` (less
near obstacles with `slow_radius`), with a velocity-error term (`velocity_gain`) that
covers the inner loop's lag. That term is also what a BC policy learns its velocity
feedback from: with `velocity_gain=0` (labels a function of position alone) BC on the
same 200 flights fell from 64% to 24% held-out success (docs/probe_v4.md), so it stays
on by default. A state that sees no point of the plan (DAgger visits such states) gets
a short OMPL replan that rejoins it; one inside the planning margin is pushed straight
away from the nearest surface.
There is no path clock, so two visits to the same state get the same label, which is
what makes the labels learnable by regression and usable for DAgger relabelling.
"""

from __future__ import annotations

import math
import zlib
from dataclasses import dataclass, replace

import numpy as np

from toolkit.collect.planner import PlannerConfig, densify, plan_path, taut_paths
from toolkit.sim.drone import MAX_SPEED, DroneConfig, clip_action
from toolkit.sim.geometry import clearance
from toolkit.sim.scene import Scene, SceneError
from toolkit.utils.errors import ConfigError, require_int, require_nonneg

SPACING = 0.1  # m between the plan's dense points


@dataclass(frozen=True)
class ExpertConfig:
    speed: float = 2.4  # m/s cruise, below max_speed to leave room for the lag term
    lookahead: float = 2.0  # m along the plan
    sight_margin: float = 0.12  # m beyond the drone's radius that a line of sight keeps
    velocity_gain: float = 0.5  # extra command per unit of velocity error (see above)
    candidates: int = 16  # OMPL plans per scene, the global plan is chosen among them
    tie: float = 0.01  # plans within this fraction of the shortest count as equally short
    rejoin_checks: int = 20_000  # validity-check budget of a rejoining replan
    # Within `slow_radius` m of an obstacle (beyond the drone's radius) the cruise speed
    # scales down linearly with the gap, to `slow_floor` of it at contact; 0: never slows.
    # Which side to pass on can be ambiguous in a view, slowing near an obstacle is not; but
    # the shipped recipe flew worse on such labels (docs/probe_v30.md), so it is off.
    slow_radius: float = 0.0
    slow_floor: float = 0.4

    def __post_init__(self) -> None:
        for name in ("speed", "lookahead", "sight_margin"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ConfigError(f"ExpertConfig.{name} must be positive, got {value!r}")
        gain = self.velocity_gain
        if not (isinstance(gain, int | float) and math.isfinite(gain) and gain >= 0):
            raise ConfigError(
                f"ExpertConfig.velocity_gain must be >= 0, got {self.velocity_gain!r}"
            )
        for name in ("candidates", "rejoin_checks"):
            require_int(self, name, 1)
        require_nonneg(self, "slow_radius")
        if not (math.isfinite(self.slow_floor) and 0 < self.slow_floor <= 1):
            raise ConfigError(f"ExpertConfig.slow_floor must be in (0, 1], got {self.slow_floor!r}")


def scene_seed(scene: Scene, seed: int = 0) -> int:
    """A planner seed derived from the scene's content (and a user seed)."""
    crc = zlib.crc32(scene.dumps().encode())
    return int(np.random.SeedSequence([crc, int(seed)]).generate_state(1)[0] % 200_003)


def global_plan(
    scene: Scene,
    seed: int = 0,
    planner: PlannerConfig | None = None,
    expert: ExpertConfig | None = None,
    drone: DroneConfig | None = None,
) -> np.ndarray | None:
    """One of `expert.candidates` OMPL paths, pulled taut (`PlannerConfig.taut`), or None.

    Near-shortest paths around an obstacle often differ only in the side they take, and
    which of them a seed finds first is chance. So among the paths within `tie` of the
    shortest, a fixed rule picks: the one that passes furthest to the left of the
    start-goal line, then the lowest. Two seeds that find the same sides pick the same.
    """
    planner, expert = planner or PlannerConfig(), expert or ExpertConfig()
    base = scene_seed(scene, seed)
    raw = replace(planner, taut=False)  # each candidate is pulled taut below
    paths = [
        plan_path(scene, raw, base * expert.candidates + k, drone) for k in range(expert.candidates)
    ]
    paths = [p for p in paths if p is not None]
    if not paths:
        return None
    # Rank on coarse taut chains, whose lengths depend on the side a path takes and not on
    # where its samples fell; then refine only the one chosen.
    ranked = paths
    if planner.taut:
        ranked = taut_paths(scene, paths, planner, drone, (1.6, 0.8), check=False)
    lengths = np.array([np.linalg.norm(np.diff(p, axis=0), axis=1).sum() for p in ranked])
    near = [i for i, n in enumerate(lengths) if n <= lengths.min() * (1 + expert.tie)]
    best = max(near, key=lambda i: _side_key(ranked[i], scene))
    if not planner.taut:
        return paths[best]
    fine = taut_paths(scene, [ranked[best]], planner, drone, (0.4, 0.2))[0]
    return paths[best] if fine is None else fine


def _side_key(path: np.ndarray, scene: Scene) -> tuple[float, float]:
    """(mean leftward offset, minus mean height) of a path's dense points."""
    a, b = np.asarray(scene.start_position), np.asarray(scene.goal_position)
    heading = (b - a)[:2] / max(np.linalg.norm((b - a)[:2]), 1e-9)
    left = np.array([-heading[1], heading[0]])
    dense = densify(path, SPACING)
    offset = (dense[:, :2] - a[:2]) @ left
    return round(float(offset.mean()), 1), -round(float(dense[:, 2].mean()), 1)


class PlanExpert:
    """`reset()` then `act(obs) -> action`, like every policy in the toolkit; `act` keeps
    no state between calls."""

    def __init__(
        self,
        scene: Scene,
        plan: np.ndarray,
        max_speed: float,
        cfg: ExpertConfig | None = None,
        planner: PlannerConfig | None = None,
        drone: DroneConfig | None = None,
        seed: int = 0,
    ) -> None:
        self.scene, self.max_speed = scene, max_speed
        self.cfg, self.planner = cfg or ExpertConfig(), planner or PlannerConfig()
        self.drone, self.seed = drone or DroneConfig(), seed
        self.plan = densify(plan, SPACING)
        self.arc = np.concatenate(
            [[0.0], np.cumsum(np.linalg.norm(np.diff(self.plan, axis=0), axis=1))]
        )
        self.sight = self.drone.radius + self.cfg.sight_margin
        self.rejoins = 0  # how often a label needed a replan (a figure for DAgger)

    @property
    def length(self) -> float:
        return float(self.arc[-1])

    def reset(self) -> None:
        pass

    def act(self, obs: dict) -> np.ndarray:
        state = np.asarray(obs["state"], dtype=np.float64)
        return self.label(state[:3], state[3:6])

    # -- the label ---------------------------------------------------------------------------
    def _visible(self, p: np.ndarray, targets: np.ndarray) -> np.ndarray:
        """Which of `targets` (K, 3) p sees with the sight margin (segments sampled finely)."""
        t = np.linspace(0.0, 1.0, 12)[None, :, None]
        pts = p[None, None, :] + t * (targets[:, None, :] - p[None, None, :])
        clear = clearance(self.scene.obstacles, pts.reshape(-1, 3)).reshape(len(targets), -1)
        return clear.min(axis=1) >= self.sight

    def aim(self, p: np.ndarray) -> np.ndarray:
        """The point the expert flies towards from position p."""
        i = int(np.argmin(np.linalg.norm(self.plan - p, axis=1)))
        ahead = np.flatnonzero(
            (self.arc >= self.arc[i]) & (self.arc <= self.arc[i] + self.cfg.lookahead)
        )
        seen = ahead[self._visible(p, self.plan[ahead])]
        if len(seen):
            return self.plan[seen.max()]
        return self._rejoin(p, self.plan[ahead.max()])

    def _rejoin(self, p: np.ndarray, target: np.ndarray) -> np.ndarray:
        """First corner of a short OMPL plan from p to `target`, or an escape point."""
        self.rejoins += 1
        # Plan with a slimmer probe: p may sit inside the full planning margin.
        slim = replace(self.planner, margin=0.05, attempts=1, max_checks=self.cfg.rejoin_checks)
        key = np.round(p, 2).tobytes()
        seed = (scene_seed(self.scene, self.seed) * 7 + zlib.crc32(key)) % 200_003
        try:
            local = replace(
                self.scene,
                start_position=tuple(float(x) for x in p),
                goal_position=tuple(float(x) for x in target),
            )
        except SceneError:  # p is outside the bounds or touching an obstacle
            return p + self._escape(p)
        path = plan_path(local, slim, seed, self.drone)
        if path is not None and len(path) > 1:
            return path[1]
        return p + self._escape(p)

    def _escape(self, p: np.ndarray, h: float = 0.05) -> np.ndarray:
        """A unit step up the clearance field's gradient."""
        offsets = np.vstack([np.eye(3) * h, -np.eye(3) * h])
        c = clearance(self.scene.obstacles, p + offsets)
        g = c[:3] - c[3:]
        n = np.linalg.norm(g)
        return g / n if n > 1e-9 else np.array([0.0, 0.0, 1.0])

    def speed(self, p: np.ndarray) -> float:
        """The cruise speed at p: `cfg.speed`, less within `cfg.slow_radius` of an obstacle."""
        if not self.cfg.slow_radius or not self.scene.obstacles:
            return self.cfg.speed
        gap = float(clearance(self.scene.obstacles, p, ground=False)[0]) - self.drone.radius
        floor = self.cfg.slow_floor
        scale = floor + (1.0 - floor) * min(max(gap, 0.0) / self.cfg.slow_radius, 1.0)
        return self.cfg.speed * scale

    def label(self, p: np.ndarray, v: np.ndarray) -> np.ndarray:
        to = self.aim(p) - p
        dist = np.linalg.norm(to)
        direction = to / dist if dist > 1e-6 else self.plan[-1] - self.plan[-2]
        direction = direction / max(np.linalg.norm(direction), 1e-9)
        v_des = self.speed(p) * direction
        cmd = v_des + self.cfg.velocity_gain * (v_des - v)
        return clip_action(cmd / self.max_speed).astype(np.float32)


# The default plan margin less the default sight margin: lines of sight may cut inside the
# plan by this much, as the plan's corners are cut.
SIGHT_GAP = PlannerConfig.margin - ExpertConfig.sight_margin


def with_margin(
    planner: PlannerConfig, expert: ExpertConfig, margin: float
) -> tuple[PlannerConfig, ExpertConfig]:
    """The configs of an expert that keeps `margin` m (beyond the drone's radius) from
    obstacles: its plan at `margin`, its lines of sight `SIGHT_GAP` closer."""
    if not (math.isfinite(margin) and margin > SIGHT_GAP):
        raise ConfigError(f"the expert's margin must exceed {SIGHT_GAP:.2f} m, got {margin!r}")
    return replace(planner, margin=margin), replace(
        expert, sight_margin=round(margin - SIGHT_GAP, 6)
    )


def make_expert(
    scene: Scene,
    seed: int = 0,
    planner: PlannerConfig | None = None,
    expert: ExpertConfig | None = None,
    max_speed: float = MAX_SPEED,
    drone: DroneConfig | None = None,
) -> PlanExpert | None:
    """Plan `scene` once and wrap the plan; None when OMPL finds no path. The same scene
    and seed give the same expert in any process. A planner margin wider than the
    default that leaves no path falls back to the default margin (the families guarantee
    a corridor for that one only)."""
    planner, expert = planner or PlannerConfig(), expert or ExpertConfig()
    plan = global_plan(scene, seed, planner, expert, drone)
    if plan is None and planner.margin > PlannerConfig.margin:
        planner, expert = with_margin(planner, expert, PlannerConfig.margin)
        plan = global_plan(scene, seed, planner, expert, drone)
    if plan is None:
        return None
    return PlanExpert(scene, plan, max_speed, expert, planner, drone, seed)
