"""Scene specs in the `toolkit-scene/1` format (DESIGN §3).

A scene is plain data: bounds, a start, a goal and a list of MuJoCo primitive obstacles.
Loading is strict: every bad value raises :class:`SceneError` with a one-line message that
names the offending field, e.g. ``obstacles[2].size: box needs 3 values, got 2``.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from toolkit.sim.geometry import obstacle_distances

FORMAT = "toolkit-scene/1"

# Number of `size` values for each MuJoCo primitive, with their meaning.
SIZE_COUNTS: dict[str, int] = {
    "cylinder": 2,  # radius, half-height
    "box": 3,  # half-extents
    "sphere": 1,  # radius
    "capsule": 2,  # radius, half-length of the segment
    "ellipsoid": 3,  # radii
}
OBSTACLE_TYPES = tuple(SIZE_COUNTS)


class SceneError(ValueError):
    """A scene spec that does not follow `toolkit-scene/1`. The message names the field."""


def _vector(value: Any, n: int | None, where: str) -> tuple[float, ...]:
    if not isinstance(value, list | tuple):
        raise SceneError(f"{where}: expected a list of numbers, got {value!r}")
    if n is not None and len(value) != n:
        raise SceneError(f"{where}: expected {n} values, got {len(value)}")
    out = []
    for i, v in enumerate(value):
        if isinstance(v, bool) or not isinstance(v, int | float):
            raise SceneError(f"{where}[{i}]: expected a number, got {v!r}")
        if not math.isfinite(v):
            raise SceneError(f"{where}[{i}]: must be finite, got {v!r}")
        out.append(float(v))
    return tuple(out)


def _number(value: Any, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise SceneError(f"{where}: expected a number, got {value!r}")
    if not math.isfinite(value):
        raise SceneError(f"{where}: must be finite, got {value!r}")
    return float(value)


def _keys(d: Any, required: set[str], optional: set[str], where: str) -> dict:
    if not isinstance(d, dict):
        raise SceneError(f"{where or 'scene'}: expected an object, got {type(d).__name__}")
    prefix = f"{where}." if where else ""
    missing = sorted(required - d.keys())
    if missing:
        raise SceneError(f"{prefix}{missing[0]}: missing")
    unknown = sorted(d.keys() - required - optional)
    if unknown:
        raise SceneError(f"{prefix}{unknown[0]}: unknown field")
    return d


@dataclass(frozen=True)
class Obstacle:
    """One MuJoCo primitive. `size` follows MuJoCo's geom semantics; `quat` is [w, x, y, z]."""

    type: str
    pos: tuple[float, float, float]
    size: tuple[float, ...]
    quat: tuple[float, float, float, float] = (1.0, 0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        where = "obstacle"
        if not isinstance(self.type, str) or self.type not in SIZE_COUNTS:
            raise SceneError(
                f"{where}.type: unknown type {self.type!r}, expected one of "
                f"{', '.join(OBSTACLE_TYPES)}"
            )
        object.__setattr__(self, "pos", _vector(self.pos, 3, f"{where}.pos"))
        n = SIZE_COUNTS[self.type]
        size = _vector(self.size, None, f"{where}.size")
        if len(size) != n:
            raise SceneError(f"{where}.size: {self.type} needs {n} values, got {len(size)}")
        for i, s in enumerate(size):
            if s <= 0:
                raise SceneError(f"{where}.size[{i}]: must be positive, got {s}")
        object.__setattr__(self, "size", size)
        quat = _vector(self.quat, 4, f"{where}.quat")
        norm = math.sqrt(sum(q * q for q in quat))
        if norm < 1e-9:
            raise SceneError(f"{where}.quat: must be non-zero, got {list(quat)}")
        object.__setattr__(self, "quat", tuple(q / norm for q in quat))

    @classmethod
    def from_dict(cls, d: Any, where: str = "obstacle") -> Obstacle:
        d = _keys(d, {"type", "pos", "size"}, {"quat"}, where)
        try:
            return cls(
                type=d["type"], pos=d["pos"], size=d["size"], quat=d.get("quat", (1, 0, 0, 0))
            )
        except SceneError as e:
            # Name the obstacle by its place in the list rather than generically.
            raise SceneError(where + str(e).removeprefix("obstacle")) from None

    def to_dict(self) -> dict:
        d: dict[str, Any] = {"type": self.type, "pos": list(self.pos), "size": list(self.size)}
        if self.quat != (1.0, 0.0, 0.0, 0.0):
            d["quat"] = list(self.quat)
        return d


@dataclass(frozen=True)
class Scene:
    """A `toolkit-scene/1` spec. Build with :meth:`load`, :meth:`from_dict` or a family sampler."""

    name: str
    bounds_min: tuple[float, float, float]
    bounds_max: tuple[float, float, float]
    start_position: tuple[float, float, float]
    goal_position: tuple[float, float, float]
    goal_radius: float = 1.0
    start_velocity: tuple[float, float, float] = (0.0, 0.0, 0.0)
    obstacles: tuple[Obstacle, ...] = field(default_factory=tuple)

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise SceneError(f"name: expected a non-empty string, got {self.name!r}")
        for attr, where in [
            ("bounds_min", "bounds.min"),
            ("bounds_max", "bounds.max"),
            ("start_position", "start.position"),
            ("start_velocity", "start.velocity"),
            ("goal_position", "goal.position"),
        ]:
            object.__setattr__(self, attr, _vector(getattr(self, attr), 3, where))
        object.__setattr__(self, "goal_radius", _number(self.goal_radius, "goal.radius"))
        if self.goal_radius <= 0:
            raise SceneError(f"goal.radius: must be positive, got {self.goal_radius}")
        for i, (lo, hi) in enumerate(zip(self.bounds_min, self.bounds_max, strict=True)):
            if lo >= hi:
                raise SceneError(f"bounds.max[{i}]: must exceed bounds.min[{i}] ({hi} <= {lo})")
        obstacles = tuple(self.obstacles)
        for i, ob in enumerate(obstacles):
            if not isinstance(ob, Obstacle):
                raise SceneError(f"obstacles[{i}]: expected an Obstacle, got {ob!r}")
        object.__setattr__(self, "obstacles", obstacles)
        for point, where in [
            (self.start_position, "start.position"),
            (self.goal_position, "goal.position"),
        ]:
            if not self.contains(point):
                raise SceneError(f"{where}: {list(point)} is outside the bounds")
            if obstacles:
                dist = obstacle_distances(obstacles, np.asarray([point]))[0]
                inside = np.flatnonzero(dist <= 0.0)
                if inside.size:
                    raise SceneError(f"{where}: {list(point)} is inside obstacles[{inside[0]}]")

    # -- geometry -----------------------------------------------------------------------
    def contains(self, point) -> bool:
        return all(
            lo <= p <= hi for p, lo, hi in zip(point, self.bounds_min, self.bounds_max, strict=True)
        )

    # -- (de)serialisation --------------------------------------------------------------
    @classmethod
    def from_dict(cls, d: Any) -> Scene:
        d = _keys(d, {"format", "name", "bounds", "start", "goal"}, {"obstacles"}, "")
        if d["format"] != FORMAT:
            raise SceneError(f"format: unknown format {d['format']!r}, expected {FORMAT!r}")
        bounds = _keys(d["bounds"], {"min", "max"}, set(), "bounds")
        start = _keys(d["start"], {"position"}, {"velocity"}, "start")
        goal = _keys(d["goal"], {"position"}, {"radius"}, "goal")
        raw = d.get("obstacles", [])
        if not isinstance(raw, list):
            raise SceneError(f"obstacles: expected a list, got {type(raw).__name__}")
        obstacles = tuple(Obstacle.from_dict(o, f"obstacles[{i}]") for i, o in enumerate(raw))
        return cls(
            name=d["name"],
            bounds_min=_vector(bounds["min"], 3, "bounds.min"),
            bounds_max=_vector(bounds["max"], 3, "bounds.max"),
            start_position=_vector(start["position"], 3, "start.position"),
            start_velocity=_vector(start.get("velocity", [0, 0, 0]), 3, "start.velocity"),
            goal_position=_vector(goal["position"], 3, "goal.position"),
            goal_radius=_number(goal.get("radius", 1.0), "goal.radius"),
            obstacles=obstacles,
        )

    def to_dict(self) -> dict:
        return {
            "format": FORMAT,
            "name": self.name,
            "bounds": {"min": list(self.bounds_min), "max": list(self.bounds_max)},
            "start": {"position": list(self.start_position), "velocity": list(self.start_velocity)},
            "goal": {"position": list(self.goal_position), "radius": self.goal_radius},
            "obstacles": [o.to_dict() for o in self.obstacles],
        }

    def mirrored(self) -> Scene:
        """The scene reflected through the plane y = 0 (y -> -y): the families draw a scene
        and its mirror alike, which BC's `--mirror` augmentation relies on."""

        def m(v):
            return (v[0], -v[1], v[2])

        def quat(q):  # the rotation M R M with M = diag(1, -1, 1)
            return (q[0], -q[1], q[2], -q[3])

        lo, hi = self.bounds_min, self.bounds_max
        obstacles = tuple(replace(o, pos=m(o.pos), quat=quat(o.quat)) for o in self.obstacles)
        return replace(
            self,
            name=f"{self.name}-mirrored",
            bounds_min=(lo[0], -hi[1], lo[2]),
            bounds_max=(hi[0], -lo[1], hi[2]),
            start_position=m(self.start_position),
            start_velocity=m(self.start_velocity),
            goal_position=m(self.goal_position),
            obstacles=obstacles,
        )

    @classmethod
    def loads(cls, text: str) -> Scene:
        try:
            d = json.loads(text, parse_constant=_reject_constant)
        except json.JSONDecodeError as e:
            raise SceneError(f"not valid JSON: {e}") from None
        return cls.from_dict(d)

    def dumps(self) -> str:
        return json.dumps(self.to_dict(), indent=2)

    @classmethod
    def load(cls, path: str | Path) -> Scene:
        """Read and validate a spec file. Errors are prefixed with the file's path."""
        path = Path(path)
        try:
            text = path.read_text()
        except OSError as e:
            raise SceneError(f"{path}: cannot read: {e.strerror or e}") from None
        try:
            return cls.loads(text)
        except SceneError as e:
            raise SceneError(f"{path}: {e}") from None

    def save(self, path: str | Path) -> None:
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(self.dumps() + "\n")


def _reject_constant(name: str) -> float:
    # JSON has no NaN or Infinity; Python's parser accepts them unless told otherwise.
    raise SceneError(f"numbers must be finite, got {name}")


def load_scene_dir(directory: str | Path) -> list[Scene]:
    """Every `*.json` spec in a directory, sorted by file name. Errors name the file."""
    directory = Path(directory)
    if not directory.is_dir():
        raise SceneError(f"{directory}: not a directory")
    paths = sorted(directory.glob("*.json"))
    if not paths:
        raise SceneError(f"{directory}: holds no *.json scene specs")
    return [Scene.load(p) for p in paths]
