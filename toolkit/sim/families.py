"""Seeded scene families: `columns` (the paper's training shape), its widenings `cylinders`,
`forest` and `groves` (`toolkit/sim/groves.py`), and the held-out `boxes`, `spheres`,
`capsules`, `walls` (slabs with gaps) and `mixed`.

Every sampled scene keeps its start and goal clear and has a collision-free corridor of
radius `FamilyConfig.clearance` (the drone's radius plus a margin) from start to goal. The
corridor is checked on a voxel grid with a Lipschitz margin, so it is guaranteed, not
hoped for; a draw that fails is redrawn from the same seeded stream.
"""

from __future__ import annotations

import math
import zlib
from dataclasses import dataclass, replace

import numpy as np

from toolkit.sim.geometry import axis_quat, clearance, has_corridor, random_quat, yaw_quat
from toolkit.sim.groves import groves
from toolkit.sim.scene import Obstacle, Scene
from toolkit.utils.errors import ConfigError

FAMILIES = (
    "columns", "boxes", "spheres", "capsules", "walls", "mixed", "cylinders", "forest", "groves"
)  # fmt: skip
# `cylinders` widens `columns` (still only cylinders) for generalisation: radii, lengths,
# tilt up to lying flat, and cylinders floating clear of the ground. `forest` widens it
# again: each scene draws its own density and size scale, from sparse to thick. `groves`
# groups upright columns into rows and clumps that ask for long detours.
TRAIN_FAMILIES = ("columns", "cylinders", "forest", "groves")
HELDOUT_FAMILIES = ("boxes", "spheres", "capsules", "walls", "mixed")

# Obstacles per 100 m^2 of the obstacle zone at density 1 (walls, groves: walls or groups
# per 10 m of length).
_BASE_DENSITY = {
    "columns": 7.0,
    "boxes": 5.0,
    "spheres": 6.0,
    "capsules": 6.0,
    "walls": 1.2,
    "mixed": 6.0,
    "cylinders": 7.0,
    "forest": 7.0,
    "groves": 2.0,
}

# Families whose scenes draw their own (density, size_scale) multipliers, log-uniform in
# these ranges, on top of FamilyConfig's.
_PER_SCENE = {"forest": ((0.5, 2.5), (0.6, 1.8))}


@dataclass(frozen=True)
class FamilyConfig:
    length: float = 20.0  # m, the arena along x; start near -length/2, goal near +length/2
    width: float = 12.0  # m, the arena along y
    height: float = 5.0  # m, the ceiling
    density: float = 1.0  # multiplier on each family's base obstacle count
    size_scale: float = 1.0  # multiplier on obstacle sizes
    clearance: float = 0.45  # m, corridor radius: drone radius 0.25 + margin 0.2
    goal_radius: float = 1.0
    max_attempts: int = 200
    # m: the heights that start and goal are drawn from; the top is held 1 m under the ceiling
    endpoint_height: tuple[float, float] = (1.0, 2.5)

    def __post_init__(self) -> None:
        for name in ("length", "width", "height", "size_scale", "clearance", "goal_radius"):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
                raise ConfigError(f"FamilyConfig.{name} must be a positive number, got {value!r}")
        if not (math.isfinite(self.density) and self.density >= 0):
            raise ConfigError(f"FamilyConfig.density must be >= 0, got {self.density!r}")
        if self.length < 10 or self.width < 4 or self.height < 2.5:
            raise ConfigError(
                f"FamilyConfig arena too small: length={self.length} (>= 10), "
                f"width={self.width} (>= 4), height={self.height} (>= 2.5)"
            )
        if self.max_attempts < 1:
            raise ConfigError(f"FamilyConfig.max_attempts must be >= 1, got {self.max_attempts}")
        lo, hi = self.endpoint_height
        if not 0.5 <= lo <= min(hi, self.height - 1.0):
            raise ConfigError("FamilyConfig.endpoint_height must be (low, high), 0.5 <= low <= "
                              f"high, low <= height - 1; got {self.endpoint_height!r}")  # fmt: skip

    @property
    def zone(self) -> tuple[float, float, float, float]:
        """(x0, x1, y0, y1) where obstacles are placed."""
        return (-self.length / 2 + 3.0, self.length / 2 - 3.0, -self.width / 2, self.width / 2)


def _count(rng: np.random.Generator, family: str, cfg: FamilyConfig) -> int:
    x0, x1, y0, y1 = cfg.zone
    if family in ("walls", "groves"):
        mean = _BASE_DENSITY[family] * cfg.density * (x1 - x0) / 10.0
    else:
        mean = _BASE_DENSITY[family] * cfg.density * (x1 - x0) * (y1 - y0) / 100.0
    return int(rng.poisson(mean)) if mean > 0 else 0


def _log_uniform(rng: np.random.Generator, lo: float, hi: float) -> float:
    return float(np.exp(rng.uniform(np.log(lo), np.log(hi))))


def _xy(rng: np.random.Generator, cfg: FamilyConfig) -> tuple[float, float]:
    x0, x1, y0, y1 = cfg.zone
    return float(rng.uniform(x0, x1)), float(rng.uniform(y0, y1))


def _column(rng, cfg, s) -> Obstacle:
    x, y = _xy(rng, cfg)
    half = cfg.height / 2 + 0.5
    return Obstacle("cylinder", (x, y, half), (float(rng.uniform(0.25, 0.6) * s), half))


def _cylinder(rng, cfg, s) -> Obstacle:
    """A cylinder of any radius and length, upright to lying flat, grounded or floating."""
    x, y = _xy(rng, cfg)
    r = float(rng.uniform(0.15, 0.8) * s)
    tilt, yaw = (
        float(rng.uniform(0, np.pi / 2) ** 1.5 / (np.pi / 2) ** 0.5),
        rng.uniform(0, 2 * np.pi),
    )
    axis = np.array([np.sin(tilt) * np.cos(yaw), np.sin(tilt) * np.sin(yaw), np.cos(tilt)])
    if rng.random() < 0.5:  # grounded and reaching past the ceiling, like a column or a log
        half = float(rng.uniform(0.5, 1.0) * cfg.height / max(np.cos(tilt), 0.35))
        z = float(rng.uniform(0, cfg.height / 2))
    else:  # floating clear of the ground
        half = float(rng.uniform(0.4, 2.0) * s)
        z = float(rng.uniform(0.8, cfg.height - 0.8))
    return Obstacle("cylinder", (x, y, z), (r, half), axis_quat(axis))


def _box(rng, cfg, s) -> Obstacle:
    x, y = _xy(rng, cfg)
    hz = float(rng.uniform(0.6, cfg.height / 2))
    size = (float(rng.uniform(0.3, 1.0) * s), float(rng.uniform(0.3, 1.0) * s), hz)
    return Obstacle("box", (x, y, hz), size, yaw_quat(float(rng.uniform(0, np.pi))))


def _sphere(rng, cfg, s) -> Obstacle:
    x, y = _xy(rng, cfg)
    r = float(rng.uniform(0.4, 1.1) * s)
    return Obstacle("sphere", (x, y, float(rng.uniform(0.6, cfg.height - 0.6))), (r,))


def _capsule(rng, cfg, s) -> Obstacle:
    x, y = _xy(rng, cfg)
    axis = rng.normal(size=3)
    axis /= np.linalg.norm(axis)
    size = (float(rng.uniform(0.15, 0.4) * s), float(rng.uniform(0.8, 2.2) * s))
    z = float(rng.uniform(0.8, cfg.height - 0.8))
    return Obstacle("capsule", (x, y, z), size, axis_quat(axis))


def _ellipsoid(rng, cfg, s) -> Obstacle:
    x, y = _xy(rng, cfg)
    radii = tuple(float(v) for v in rng.uniform(0.3, 1.2, size=3) * s)
    z = float(rng.uniform(0.6, cfg.height - 0.6))
    return Obstacle("ellipsoid", (x, y, z), radii, random_quat(rng))


def _walls(rng: np.random.Generator, cfg: FamilyConfig, n: int) -> list[Obstacle]:
    """Slabs across the course, each with one or two gaps; walls reach past the ceiling."""
    x0, x1, _, _ = cfg.zone
    n = max(n, 1)
    obstacles = []
    span = cfg.width / 2 + 2.0  # walls run past the side bounds
    half_z = cfg.height / 2 + 0.5
    for xc in np.linspace(x0, x1, n + 2)[1:-1]:
        xc = float(xc + rng.uniform(-0.5, 0.5) * (x1 - x0) / (n + 1))
        yaw = float(rng.uniform(-0.3, 0.3))
        thick = float(rng.uniform(0.1, 0.3) * cfg.size_scale)
        gaps = []
        for _ in range(int(rng.integers(1, 3))):
            w = float(rng.uniform(1.6, 2.6))
            c = float(rng.uniform(-cfg.width / 2 + w / 2 + 0.5, cfg.width / 2 - w / 2 - 0.5))
            gaps.append((c - w / 2, c + w / 2))
        gaps.sort()
        # Solid segments are the complement of the gaps along the wall.
        edges, pos = [], -span
        for lo, hi in gaps:
            if lo > pos:
                edges.append((pos, lo))
            pos = max(pos, hi)
        edges.append((pos, span))
        c, s = math.cos(yaw), math.sin(yaw)
        for lo, hi in edges:
            if hi - lo < 0.05:
                continue
            mid = (lo + hi) / 2
            obstacles.append(
                Obstacle(
                    "box",
                    (xc - s * mid, c * mid, half_z),
                    (thick, (hi - lo) / 2, half_z),
                    yaw_quat(yaw),
                )
            )
    return obstacles


_MAKERS = {
    "columns": (_column,),
    "cylinders": (_cylinder,),
    "forest": (_cylinder,),
    "boxes": (_box,),
    "spheres": (_sphere,),
    "capsules": (_capsule,),
    "mixed": (_column, _box, _sphere, _capsule, _ellipsoid),
}


def _endpoints(rng: np.random.Generator, cfg: FamilyConfig):
    ymax = cfg.width / 2 - 2.0
    zmin, zmax = cfg.endpoint_height[0], min(cfg.endpoint_height[1], cfg.height - 1.0)
    start = (-cfg.length / 2 + 1.0, float(rng.uniform(-ymax, ymax)), float(rng.uniform(zmin, zmax)))
    goal = (cfg.length / 2 - 1.0, float(rng.uniform(-ymax, ymax)), float(rng.uniform(zmin, zmax)))
    return start, goal


def family_rng(family: str, seed: int) -> np.random.Generator:
    # crc32, not hash(): Python salts str hashes per process.
    return np.random.default_rng([seed, zlib.crc32(family.encode())])


def sample_scene(family: str, seed: int, config: FamilyConfig | None = None) -> Scene:
    """Draw one scene of `family`; the same (family, seed, config) always gives the same scene."""
    if family not in FAMILIES:
        raise ConfigError(f"unknown family {family!r}, expected one of {', '.join(FAMILIES)}")
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
        raise ConfigError(f"seed must be a non-negative integer, got {seed!r}")
    cfg = config or FamilyConfig()
    rng = family_rng(family, int(seed))
    bounds_min = (-cfg.length / 2, -cfg.width / 2, 0.2)
    bounds_max = (cfg.length / 2, cfg.width / 2, cfg.height)
    keep_clear = max(1.5, cfg.goal_radius + cfg.clearance)
    base = cfg
    for _ in range(cfg.max_attempts):
        if family in _PER_SCENE:
            (d0, d1), (s0, s1) = _PER_SCENE[family]
            cfg = replace(
                base,
                density=base.density * _log_uniform(rng, d0, d1),
                size_scale=base.size_scale * _log_uniform(rng, s0, s1),
            )
        start, goal = _endpoints(rng, cfg)
        n = _count(rng, family, cfg)
        if family == "walls":
            candidates = _walls(rng, cfg, n)
        elif family == "groves":
            candidates = groves(rng, cfg, n)
        else:
            makers = _MAKERS[family]
            candidates = [
                makers[int(rng.integers(len(makers)))](rng, cfg, cfg.size_scale) for _ in range(n)
            ]
        ends = np.array([start, goal])
        obstacles = [
            ob for ob in candidates if clearance([ob], ends, ground=False).min() > keep_clear
        ]
        if family == "walls" and len(obstacles) != len(candidates):
            continue  # a wall with a segment removed would no longer be a wall
        scene = Scene(
            name=f"{family}-{int(seed):04d}",
            bounds_min=bounds_min,
            bounds_max=bounds_max,
            start_position=start,
            goal_position=goal,
            goal_radius=cfg.goal_radius,
            obstacles=tuple(obstacles),
        )
        if has_corridor(scene, cfg.clearance):
            return scene
    raise RuntimeError(
        f"no solvable {family} scene in {cfg.max_attempts} draws for seed {seed}; "
        "lower FamilyConfig.density or size_scale"
    )


def seeded_scene(family: str, seed: int, config: FamilyConfig | None = None) -> Scene:
    """The scene that `UavAvoidEnv(family=family).reset(seed=seed)` draws, so that a loop
    which hands the env its scene flies the same episodes as one that seeds it."""
    return sample_scene(family, int(np.random.default_rng(seed).integers(2**31 - 1)), config)
