"""Where the obstacle was when a policy hit it (issue 13, after probe v47). `failures` sorts
failed flights by how they ended; most end against an obstacle. This asks, for each of
those, where the obstacle lay from the drone at contact: in the camera's view, off to the
side, or behind (or the ground), and for a side hit how many steps before contact the
obstacle was last in view. A head-on hit is a decision the policy got wrong with the
obstacle in sight; a side hit is one it had to remember through the 4-frame window.

The bearing is that of the obstacle's nearest surface point (its distance field's
gradient), against the camera's axis: level, along the heading to the goal, which the env
holds. The drone's tilt, which turns the camera a little, and occlusion are left out.
It reads evaluations already flown (probe v44's `bc-bf16` seeds, the shipped policy's
`failures` run), so it runs no policy:

    python -m experiments.contacts   # about a minute
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from experiments import failures, probe_v45
from experiments.results import ROW_ORDER, write_probe_docs
from experiments.study import ROOT, SUITES
from toolkit.eval.suites import suite_rows
from toolkit.sim.geometry import obstacle_distances
from toolkit.sim.scene import Scene

NAME = "contacts"
KINDS = ("in view", "side", "behind", "ground")
ARMS = ((probe_v45.V44_OUT, "bc-bf16", (0, 1, 2)), (failures.OUT, "shipped", (0,)))
ASPECT = 72 / 128  # frame height / width


def bearing(ob, p: np.ndarray, yaw: float) -> tuple[float, float]:
    """(azimuth, elevation) in degrees of `ob`'s nearest surface point from `p`, azimuth
    measured from the heading `yaw` (radians)."""
    e = 1e-4 * np.eye(3)
    grad = [obstacle_distances([ob], np.stack([p + e[i], p - e[i]]))[:, 0] for i in range(3)]
    v = -np.array([g[0] - g[1] for g in grad])  # toward the obstacle
    az = (math.degrees(math.atan2(v[1], v[0]) - yaw) + 180) % 360 - 180
    return az, math.degrees(math.atan2(v[2], math.hypot(v[0], v[1])))


def contact(scene: Scene, path: np.ndarray, hfov_deg: float = 90.0) -> dict:
    """The kind of a collision that ended `path` (positions, oldest first), its azimuth and
    the steps since the hit obstacle was last in view (None: the ground, or never)."""
    p = path[-1]
    obs = scene.obstacles
    dist = obstacle_distances(obs, p[None])[0] if obs else np.array([np.inf])
    if p[2] <= dist.min():
        return {"kind": "ground", "azimuth": None, "since_view": None}
    ob = obs[int(np.argmin(dist))]
    start, goal = np.asarray(scene.start_position), np.asarray(scene.goal_position)
    yaw = math.atan2(goal[1] - start[1], goal[0] - start[0])
    half_h = hfov_deg / 2
    half_v = math.degrees(math.atan(math.tan(math.radians(half_h)) * ASPECT))

    def seen(q: np.ndarray) -> bool:
        az, el = bearing(ob, q, yaw)
        return abs(az) <= half_h and abs(el) <= half_v

    az, _ = bearing(ob, p, yaw)
    back = next((k for k in range(len(path)) if seen(path[-1 - k])), None)
    kind = "in view" if back == 0 else "side" if abs(az) <= 135 else "behind"
    return {"kind": kind, "azimuth": az, "since_view": back}


def arm_contacts(out: Path, arm: str, seeds: tuple[int, ...]) -> dict[str, list[dict]]:
    """Row -> the contacts of every collision in out/eval/ARM-SEED, seeds pooled."""
    rows: dict[str, list[dict]] = {}
    for seed in seeds:
        for suite in SUITES:
            where = out / "eval" / f"{arm}-{seed}" / suite
            result = json.loads((where / "results.json").read_text())
            paths = json.loads((where / "trajectories.json").read_text())
            hfov = result.get("view", {}).get("hfov_deg", 90.0)
            scenes = suite_rows(suite, max(e["index"] for e in result["episodes"]) + 1)
            for e in result["episodes"]:
                if e["collision"]:
                    path = np.array(paths[f"{e['row']}#{e['index']}"])[:, :3]
                    hit = contact(scenes[e["row"]][e["index"]], path, hfov)
                    rows.setdefault(e["row"], []).append(hit)
    return {r: rows[r] for r in ROW_ORDER if r in rows}


def table(rows: dict[str, list[dict]]) -> list[str]:
    lines = ["| row | collisions | " + " | ".join(KINDS) + " | side: steps since in view |",
             "|---|---|" + "---|" * len(KINDS) + "---|"]  # fmt: skip
    for row, hits in {**rows, "all rows": [h for r in rows.values() for h in r]}.items():
        backs = [h["since_view"] for h in hits if h["kind"] == "side" and h["since_view"]]
        since = f"{np.median(backs):.0f} (max {max(backs)})" if backs else "–"
        counts = [sum(h["kind"] == k for h in hits) for k in KINDS]
        lines.append(f"| {row} | {len(hits)} | " + " | ".join(map(str, counts)) + f" | {since} |")
    return lines


def report(docs: Path, arms=ARMS) -> Path:
    lines = [
        "# Where the obstacle was at contact",
        "",
        "Written by `python -m experiments.contacts` from real evaluations.",
        "",
        "Each collision of a policy's evaluation on the first 60 scenes of every suite row, "
        "sorted by where the hit obstacle's nearest surface point lay from the drone at "
        "contact: inside the camera's view (a level camera along the heading to the goal, "
        "which the env holds; tilt and occlusion left out), off to the side (within 135 "
        "degrees of the heading), behind, or the ground. For a side hit, the steps (0.1 s "
        "each) since that point was last in view: the frame stack holds 4.",
    ]
    data = {}
    for out, arm, seeds in arms:
        if not all((out / "eval" / f"{arm}-{k}").exists() for k in seeds):
            continue
        rows = arm_contacts(out, arm, seeds)
        data[arm] = {"seeds": list(seeds), "rows": rows}
        lines += ["", f"`{arm}`, seeds {', '.join(map(str, seeds))} pooled:", "", *table(rows)]
    return write_probe_docs(docs, NAME, lines, data)


if __name__ == "__main__":
    print(f"wrote {report(ROOT / 'docs')}")
