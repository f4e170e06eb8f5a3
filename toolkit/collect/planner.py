"""OMPL path planning for the drone's centre, with MuJoCo collision as state validity.

The planned point is the centre of a probe sphere of radius drone radius + `margin`; the
margin must exceed the expert's tracking error so that the airframe itself stays clear.

Planning is deterministic: OMPL's RNG is seeded, every solve stops after a budget of
validity checks (never after seconds, which would change the answer on a loaded machine),
and the solution is shortened by a deterministic string-pulling pass instead of OMPL's
time-limited `simplifySolution`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from toolkit.collect.tighten import tighten
from toolkit.sim.drone import PLAN_MARGIN, DroneConfig
from toolkit.sim.scene import Scene
from toolkit.sim.world import build_probe_model
from toolkit.utils.errors import ConfigError, require_int

PLANNERS = ("rrtconnect", "bitstar", "rrtstar")


@dataclass(frozen=True)
class PlannerConfig:
    planner: str = "rrtconnect"
    margin: float = PLAN_MARGIN  # m beyond the drone's radius
    max_checks: int = 200_000  # validity checks per attempt: the work bound, not seconds
    attempts: int = 3  # fresh solves before a scene counts as unsolvable
    cost_factor: float = 1.15  # optimising planners stop at this times the straight distance
    check_resolution: float = 0.01  # m, the final re-check of the smoothed path
    bounds_margin: float = 0.3  # m the centre keeps from the scene bounds
    taut: bool = True  # pull the path taut (toolkit/collect/tighten.py): seed-independent

    def __post_init__(self) -> None:
        if self.planner not in PLANNERS:
            raise ConfigError(
                f"PlannerConfig.planner must be one of {', '.join(PLANNERS)}, got {self.planner!r}"
            )
        for name in ("margin", "cost_factor", "check_resolution", "bounds_margin"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ConfigError(f"PlannerConfig.{name} must be positive, got {value!r}")
        if self.cost_factor < 1:
            raise ConfigError(f"PlannerConfig.cost_factor must be >= 1, got {self.cost_factor}")
        for name in ("attempts", "max_checks"):
            require_int(self, name, 1)


class ProbeChecker:
    """Is a sphere of `radius` at point p free of the ground and every obstacle?"""

    def __init__(self, scene: Scene, radius: float) -> None:
        self.model = build_probe_model(scene, radius)
        self.data = mujoco.MjData(self.model)
        self.checks = 0

    def __call__(self, x: float, y: float, z: float) -> bool:
        d = self.data
        d.qpos[0], d.qpos[1], d.qpos[2] = x, y, z
        mujoco.mj_kinematics(self.model, d)
        mujoco.mj_collision(self.model, d)
        self.checks += 1
        return d.ncon == 0

    def path_is_clear(self, path: np.ndarray, resolution: float) -> bool:
        return all(self(*p) for p in densify(path, resolution).tolist())

    def segment_is_clear(self, a: np.ndarray, b: np.ndarray, resolution: float) -> bool:
        return self.path_is_clear(np.stack([a, b]), resolution)


def string_pull(path: np.ndarray, clear, rounds: int = 3, spacing: float = 0.5) -> np.ndarray:
    """Shorten a polyline deterministically: from each kept vertex jump to the farthest
    vertex it sees (`clear(a, b)`), then densify and repeat, so the path tightens towards
    the shortest one of its homotopy class."""
    for _ in range(rounds):
        out, i = [path[0]], 0
        while i < len(path) - 1:
            j = len(path) - 1
            while j > i + 1 and not clear(path[i], path[j]):
                j -= 1
            out.append(path[j])
            i = j
        tight = np.array(out)
        if len(tight) == len(path) and np.allclose(tight, path):
            break
        path = densify(tight, spacing) if _ < rounds - 1 else tight
    return tight


def densify(path: np.ndarray, resolution: float) -> np.ndarray:
    """Points along a polyline no more than `resolution` apart, vertices included."""
    out = [path[:1]]
    for a, b in zip(path[:-1], path[1:], strict=True):
        n = max(1, int(math.ceil(np.linalg.norm(b - a) / resolution)))
        t = np.arange(1, n + 1)[:, None] / n
        out.append(a + t * (b - a))
    return np.concatenate(out)


def planning_bounds(scene: Scene, cfg: PlannerConfig, drone: DroneConfig) -> tuple:
    """(low, high) corners of the box the planned centre stays in."""
    start, goal = np.asarray(scene.start_position), np.asarray(scene.goal_position)
    low = np.asarray(scene.bounds_min) + cfg.bounds_margin
    high = np.asarray(scene.bounds_max) - cfg.bounds_margin
    low[2] = max(low[2], drone.radius + cfg.margin)  # the ground is a collision anyway
    return np.minimum(low, np.minimum(start, goal)), np.maximum(high, np.maximum(start, goal))


def taut_paths(
    scene: Scene,
    paths: list[np.ndarray],
    cfg: PlannerConfig,
    drone: DroneConfig | None = None,
    spacings: tuple[float, ...] = (1.6, 0.8, 0.4, 0.2),
    check: bool = True,
) -> list[np.ndarray | None]:
    """Each path pulled taut (toolkit/collect/tighten.py); None where that fails the
    planner's collision check. Unchecked (`check=False`), a coarse chain's chords may cut
    corners, but its length still ranks homotopy classes."""
    drone = drone or DroneConfig()
    low, high = planning_bounds(scene, cfg, drone)
    radius = drone.radius + cfg.margin
    taut = tighten(paths, list(scene.obstacles), radius, low, high, spacings)
    if not check:
        return taut
    checker = ProbeChecker(scene, radius)
    return [p if checker.path_is_clear(p, cfg.check_resolution) else None for p in taut]


def _quiet_ompl():
    from ompl import util as ou

    ou.setLogLevel(ou.LOG_NONE)
    return ou


def plan_path(scene: Scene, cfg: PlannerConfig, seed: int, drone: DroneConfig | None = None):
    """A collision-free, simplified and smoothed path (N, 3) from start to goal, or None.

    `seed` fixes OMPL's sampling, so the same scene and seed give the same path in any
    process: OMPL's seed generator is reseeded before its samplers are made.
    """
    from ompl import base as ob
    from ompl import geometric as og

    ou = _quiet_ompl()
    drone = drone or DroneConfig()
    checker = ProbeChecker(scene, drone.radius + cfg.margin)
    start, goal = np.asarray(scene.start_position), np.asarray(scene.goal_position)
    if not (checker(*start) and checker(*goal)):
        return None

    space = ob.RealVectorStateSpace(3)
    bounds = ob.RealVectorBounds(3)
    low, high = planning_bounds(scene, cfg, drone)
    for i in range(3):
        bounds.setLow(i, float(low[i]))
        bounds.setHigh(i, float(high[i]))
    space.setBounds(bounds)

    for attempt in range(cfg.attempts):
        ou.RNG.setSeed(int(seed) * 7919 + attempt + 1)  # > 0, distinct per attempt
        ss = og.SimpleSetup(space)
        ss.setStateValidityChecker(lambda s: checker(s[0], s[1], s[2]))
        si = ss.getSpaceInformation()
        si.setStateValidityCheckingResolution(0.05 / space.getMaximumExtent())
        s0, s1 = space.allocState(), space.allocState()
        for i in range(3):
            s0[i], s1[i] = float(start[i]), float(goal[i])
        ss.setStartAndGoalStates(s0, s1, 1e-3)
        if cfg.planner == "rrtconnect":
            planner = og.RRTConnect(si)
        else:
            objective = ob.PathLengthOptimizationObjective(si)
            objective.setCostThreshold(
                ob.Cost(cfg.cost_factor * float(np.linalg.norm(goal - start)))
            )
            ss.setOptimizationObjective(objective)
            planner = og.BITstar(si) if cfg.planner == "bitstar" else og.RRTstar(si)
        ss.setPlanner(planner)
        budget = checker.checks + cfg.max_checks
        ss.solve(ob.PlannerTerminationCondition(lambda budget=budget: checker.checks >= budget))
        if not ss.haveExactSolutionPath():
            continue
        geometric = ss.getSolutionPath()
        path = np.array(
            [[geometric.getState(i)[k] for k in range(3)] for i in range(geometric.getStateCount())]
        )
        path = string_pull(
            path, lambda a, b: checker.segment_is_clear(a, b, cfg.check_resolution * 5)
        )
        if checker.path_is_clear(path, cfg.check_resolution):
            taut = taut_paths(scene, [path], cfg, drone)[0] if cfg.taut else None
            return path if taut is None else taut
    return None
