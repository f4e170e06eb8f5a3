"""Where the walls eval scenes' gaps lie in the camera's view (issue 13, after probe v42).
Probes v40-v42 left the same walls scenes failed by every seed, whatever the data, DAgger,
ensemble or training arrangement. The env holds the camera facing the goal (90 degrees
across), so a gap far to the side leaves the view as the drone closes in on a wall. This
measures, for each of the 60 walls scenes probe v40 flew, the bearing off the camera's axis
of each wall's nearest gap (0.45 m clear at the start's height), seen from a point on the
straight start-goal line `before` m short of the wall, and keeps the scene's worst wall. It
splits the scenes into those that every `bc-more` seed failed (probe v40's evaluations) and
the rest. Nothing is trained or flown.

    python -m experiments.walls_view   # seconds; needs out/probe-v40's evaluations
"""

from __future__ import annotations

import json
import math
from collections import defaultdict
from pathlib import Path

import numpy as np

from experiments.results import write_probe_docs
from toolkit.eval.suites import EVAL_SEED
from toolkit.sim.drone import DroneConfig
from toolkit.sim.families import sample_scene
from toolkit.sim.geometry import clearance
from toolkit.sim.scene import Obstacle, Scene
from toolkit.utils.errors import ConfigError

ROOT = Path(__file__).resolve().parents[1]
V40_EVAL = ROOT / "out" / "probe-v40" / "eval"
ARM, SEEDS, ROW, SCENES = "bc-more", (0, 1, 2), "heldout/walls", 60
BEFORE = (3.0, 5.0)  # m short of the wall
CLEAR = 0.45  # m, the corridor radius the scenes guarantee
FOVS = (DroneConfig().camera_hfov_deg, 120.0)  # degrees across: the env's, and probe v43's


def walls_of(scene: Scene) -> list[list[Obstacle]]:
    """A walls scene's segments, wall by wall: one wall's segments share yaw, thickness and
    offset along the wall's normal."""
    walls: dict = defaultdict(list)
    for ob in scene.obstacles:
        yaw = 2 * math.atan2(ob.quat[3], ob.quat[0])
        offset = ob.pos[0] * math.cos(yaw) + ob.pos[1] * math.sin(yaw)
        walls[(ob.quat, ob.size[0], round(offset, 6))].append(ob)
    return list(walls.values())


def gap_bearing(scene: Scene, wall: list[Obstacle], before: float) -> float | None:
    """Degrees off the goal-facing axis to `wall`'s nearest gap, from `before` m short of it
    on the start-goal line; None for a wall with no gap inside the bounds."""
    start, goal = np.array(scene.start_position), np.array(scene.goal_position)
    heading = math.atan2(goal[1] - start[1], goal[0] - start[0])
    q, ob = wall[0].quat, wall[0]
    yaw = 2 * math.atan2(q[3], q[0])
    u = np.linspace(-12.0, 12.0, 2401)
    line = np.c_[ob.pos[0] - u * math.sin(yaw), ob.pos[1] + u * math.cos(yaw),
                 np.full_like(u, start[2])]  # fmt: skip
    line = line[np.abs(line[:, 1]) < scene.bounds_max[1] - CLEAR]
    free = line[clearance(wall, line, ground=False) > CLEAR]
    if not len(free):
        return None
    t = (np.median(line[:, 0]) - start[0]) / (goal[0] - start[0])
    ahead = np.array([math.cos(heading), math.sin(heading)])
    eye = start[:2] + t * (goal[:2] - start[:2]) - before * ahead
    off = np.arctan2(free[:, 1] - eye[1], free[:, 0] - eye[0]) - heading
    return float(np.degrees(np.abs(np.angle(np.exp(1j * off)))).min())


def worst_bearing(scene: Scene, before: float) -> float:
    bearings = [gap_bearing(scene, w, before) for w in walls_of(scene)]
    return max((b for b in bearings if b is not None), default=0.0)


def failed_by(evals: Path, arm: str, seed: int, probe: str) -> set[int]:
    """Indices of the walls scenes that `arm`'s seed `seed` failed (its evaluation under
    `evals`, which `make PROBE` writes)."""
    path = evals / f"{arm}-{seed}" / "heldout" / "results.json"
    if not path.exists():
        raise ConfigError(f"{path} is missing: run `make {probe}` first")
    eps = json.loads(path.read_text())["episodes"]
    return {e["index"] for e in eps if e["row"] == ROW and not e["success"]}


def flown_of(hard: set[int], evals: Path, arm: str, seeds: list[int], probe: str) -> dict:
    """Of the `hard` walls scenes, how many `arm` (evaluated under `evals` by `make PROBE`)
    flies on some of `seeds` and on every one."""
    failed = [failed_by(evals, arm, k, probe) for k in seeds]
    return {"scenes": len(hard), "seeds": len(seeds),
            "flown_by_some": len(hard - set.intersection(*failed)),
            "flown_by_all": len(hard - set.union(*failed))}  # fmt: skip


def failed_everywhere(evals: Path = V40_EVAL) -> set[int]:
    """Indices of the walls scenes that every `bc-more` seed failed in probe v40."""
    return set.intersection(*(failed_by(evals, ARM, seed, "probe-v40") for seed in SEEDS))


def measure(scenes: list[Scene], failed: set[int]) -> dict:
    data: dict = {"fields_of_view_deg": list(FOVS), "failed": sorted(failed), "by_distance": {}}
    for before in BEFORE:
        worst = [worst_bearing(s, before) for s in scenes]
        groups = {}
        for name, keep in (("failed by every seed", True), ("the rest", False)):
            x = np.array([b for k, b in enumerate(worst) if (k in failed) is keep])
            beyond = {f"{fov:g}": int((x > fov / 2).sum()) for fov in FOVS}
            groups[name] = {"scenes": len(x), "median_deg": float(np.median(x)),
                            "beyond_view": beyond}  # fmt: skip
        data["by_distance"][str(before)] = groups
    return data


def write(data: dict, docs: Path) -> Path:
    lines = [
        "# Where the walls scenes' gaps lie in the camera's view",
        "",
        "Written by `python -m experiments.walls_view` (geometry only, nothing flown).",
        "",
        f"For each of the first {SCENES} `heldout/walls` eval scenes: the bearing off the "
        "goal-facing camera axis of each wall's nearest gap, 0.45 m clear at the start's "
        "height, seen from the straight start-goal line short of the wall; the scene's worst "
        f"wall. `beyond N°`: past the edge of a camera N degrees across (the env's is "
        f"{FOVS[0]:g}). "
        f"`failed by every seed`: the {len(data['failed'])} scenes every `{ARM}` seed failed "
        "in probe v40.",
        "",
        "| short of the wall | scenes | median bearing | "
        + " | ".join(f"beyond {fov:g}°" for fov in FOVS)
        + " |",
        "|---|---|---|" + "---|" * len(FOVS),
    ]
    for before, groups in data["by_distance"].items():
        for name, g in groups.items():
            beyond = " | ".join(str(n) for n in g["beyond_view"].values())
            lines.append(f"| {float(before):g} m, {name} | {g['scenes']} | "
                         f"{g['median_deg']:.0f}° | {beyond} |")  # fmt: skip
    return write_probe_docs(docs, "walls_view", lines, data)


def main() -> None:
    scenes = [sample_scene("walls", EVAL_SEED + k) for k in range(SCENES)]  # as the suite draws
    print(f"wrote {write(measure(scenes, failed_everywhere()), ROOT / 'docs')}")


if __name__ == "__main__":
    main()
