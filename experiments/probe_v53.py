"""Probe v53 (issue 13): a camera that turns toward the flight. The env holds the camera
facing the goal (the paper's), and `walls_view` found that 3 m short of a wall the gap of
7 of the 13 `walls` scenes that every `bc-more` seed fails lies past the 90-degree view's
edge. Probe v43's 120-degree camera brought those gaps into view and did not help, so here
the camera looks where the drone is told to fly instead (`toolkit collect --yaw velocity`:
the airframe turns toward the commanded horizontal velocity at up to 2 rad/s, as Agile
Autonomy yaws along its trajectory; the run records it and every evaluation flies so). The
expert, the scenes, the DART noise and the state are the same; only the pixels differ,
once the flight turns. On seeds 0-2:

  bc-yaw  probe v40's `bc-more` recipe (study v6's BC from scratch, then 8000 more steps,
          cosine from 2e-4, the last step's weights), both cycles on study v6's 800
          flights re-flown with the turning camera; fp32 (`--precision fp32`), as
          `bc-more` trained on the CPUs study v6 ran on

against probe v40's `bc-more`, the same recipe on the same flights with the held camera.
`bc-yaw` flies the first 60 scenes of every suite row, as `bc-more` did: `(seen)` pools the
first 20, `(fresh)` the other 40, which no pick has seen.

Decided before the run, on the fresh scenes:
- the turning camera is worth adopting if `bc-yaw` beats `bc-more` on the held-out mean of
  rows on at least two of the three seeds and by at least 3 points pooled;
- then it replaces the shipped policy if it also beats the shipped recipe (probe v35's
  seeds) on at least two seeds and by at least 2 points pooled, and its seed 0 flies probe
  v27's bar (82% fresh held-out, 90% fresh moved-start).
Reported beside the rule, not part of it: the walls row, and how many of the 13 walls
scenes that every `bc-more` seed failed (docs/walls_view.json) `bc-yaw` flies. No held-out
shape is trained on.

    python -m experiments.probe_v53   # about 17 min of demos, then about 60 min per seed
"""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

from experiments import probe_v19, probe_v28, probe_v40, walls_view
from experiments.probe_v37 import LR, STEPS
from experiments.probes import probe_main
from experiments.results import read_json, with_minutes, write_probe_docs
from experiments.study import (
    ROOT,
    SUITES,
    Scale,
    collect_demos,
    demo_parts,
    evaluate,
    pretrain,
)

ARM, BASE = "bc-yaw", probe_v40.ARM
SEEDS = (0, 1, 2)
YAW = ("--yaw", "velocity")
FP32 = ("--precision", "fp32")  # `bc-more`'s, on any CPU
GAIN = 0.03  # fresh held-out that the turning camera must add, pooled (set before the run)


def run_probe(
    out: Path,
    s: Scale,
    workers: int,
    seeds: tuple[int, ...] = SEEDS,
    arm: str = ARM,
    first: tuple[str, ...] = (),
) -> None:
    """`bc-more`'s recipe on the turning camera's flights; `first`: more flags for the
    first cycle (the second takes its network)."""
    w = ["--workers", str(workers)]
    demos = collect_demos(out, "demos-yaw", demo_parts(s), s, w, prefix="demos-yaw", extra=YAW)
    flights = probe_v40.flights(s)
    for seed in seeds:  # seed by seed, so a stopped probe has whole seeds
        bc = pretrain(out, out / f"{arm}-bc-s{seed}", demos, s, seed, *FP32, *first)
        run = out / f"{arm}-s{seed}"
        pretrain(out, run, demos, replace(s, bc_steps=STEPS, bc_lr=LR), seed, "--init",
                 str(bc), "--keep", "last", *FP32)  # fmt: skip
        evaluate(out, arm, seed, str(run), SUITES, flights, workers)


def hard_walls(
    out: Path, docs: Path, seeds: list[int], arm: str = ARM, probe: str = "probe-v53"
) -> dict:
    """Of the walls scenes every `bc-more` seed failed (probe v40, as walls_view records
    them), how many `arm` flies on some seed and on every seed."""
    hard = set(json.loads((docs / "walls_view.json").read_text())["failed"])
    return walls_view.flown_of(hard, out / "eval", arm, seeds, probe)


def intro(s: Scale) -> str:
    """What the tables hold beside the arm, for the probes on the turning camera."""
    return (
        f"Both fly the first {probe_v19.episodes(s)} scenes of every suite row: `(seen)` "
        f"pools the first {probe_v19.seen(s)}, `(fresh)` the others; pooled over the seeds "
        f"each ran. `{probe_v40.SHIPPED_RECIPE}` is the shipped policy's recipe on seeds 0-2 "
        "(probe v35's), `shipped` the policy shipped before it (probe v11's) and `straight` "
        "the obstacle-blind line (probe v19's, on the same scenes). Success (Wilson 95% "
        "interval). **Bold**: better than the obstacle-blind line on the same scenes; *(≤ "
        "straight)*: not."
    )


def write_turning(
    out: Path,
    docs: Path,
    s: Scale,
    name: str,
    head: list[str],
    arm: str = ARM,
    key: str = "yaw_adds",
    what: str = "the turning camera",
    beside: dict[str, dict] | None = None,
) -> Path:
    """A turning-camera probe's docs: `head` (title and recipe), the pooled tables, the
    fresh held-out means seed by seed (with `beside`'s arms: name -> probe record), the
    hard walls count and the rule against `bc-more`, whose verdict lands under `key`."""
    parts = probe_v28.split(out, s, arm)
    v40, v19 = read_json(docs / "probe_v40.json"), read_json(docs / "probe_v19.json")
    recipe, recipe_rows = probe_v40.shipped_recipe(docs)
    pooled = probe_v40.beside_bc_more(parts, arm, v40, recipe_rows)
    others = {}
    for other, record in (beside or {}).items():
        others[other] = {int(k): x for k, x in record["fresh_by_seed"][other].items()}
        pooled |= {f"{other} ({p})": record["arms"][f"{other} ({p})"] for p in ("seen", "fresh")}
    lines = [*head, "", *probe_v19.beside(pooled, v19.get("arms", {}))]
    mine = probe_v40.fresh_means(parts, arm)
    theirs = {int(k): x for k, x in v40["fresh_by_seed"][BASE].items()}
    data: dict = {"yaw": "velocity", "arms": parts,
                  "fresh_by_seed": {arm: mine, BASE: theirs, **others}}  # fmt: skip
    columns = {arm: mine, **others, BASE: theirs, probe_v40.SHIPPED_RECIPE: recipe}
    rule = "|---" * (len(columns) + 1) + "|"
    lines += ["Fresh held-out mean of rows, seed by seed:", "",
              "| seed | " + " | ".join(columns) + " |", rule]  # fmt: skip
    cell = lambda m, k: f"{100 * m[k]:.0f}%" if k in m else "–"  # noqa: E731
    for k in SEEDS:
        lines.append(f"| {k} | " + " | ".join(cell(m, k) for m in columns.values()) + " |")
    seeds = sorted(mine)
    if seeds:
        data["hard_walls"] = hard = hard_walls(out, docs, seeds, arm, name.replace("_", "-"))
        some, every = hard["flown_by_some"], hard["flown_by_all"]
        lines += ["", f"Of the {hard['scenes']} walls scenes (of the first 60) that every "
                  f"`{BASE}` seed failed, `{arm}` flies {some} on at least one of its "
                  f"{hard['seeds']} seeds and {every} on all."]  # fmt: skip
    decided, more = probe_v40.decide_against_bc_more(
        parts, arm, v40, seeds, GAIN, what, docs, v19.get("arms", {})
    )
    if "adds" in decided:
        data[key] = decided["adds"]
    if "ships" in decided:
        data["ships"] = decided["ships"]
    lines += more
    with_minutes(out, lines, data)
    return write_probe_docs(docs, name, lines, data)


def write_probe(out: Path, docs: Path, s: Scale) -> Path:
    head = [
        "# Probe v53: a camera that turns toward the flight",
        "",
        "Written by `python -m experiments.probe_v53` from a real run on a 2-core CPU.",
        "",
        f"`{ARM}` is probe v40's `{BASE}` recipe (study v6's BC from scratch, then {STEPS} "
        f"more steps of 64, cosine from {LR:g}, the last step's weights; fp32) on study v6's "
        "800 flights re-flown with `--yaw velocity`: the airframe, and so the camera, turns "
        "toward the commanded horizontal velocity (at up to 2 rad/s) instead of holding the "
        "goal's bearing. The same scenes, expert and DART noise; the pixels differ once the "
        f"flight turns. It flies with the turning camera. `{BASE}` is the held camera "
        f"(probe v40's). " + intro(s),
    ]
    return write_turning(out, docs, s, "probe_v53", head)


def main() -> None:
    probe_main(__doc__, run_probe, write_probe, ROOT / "out" / "probe-v53", SEEDS, scale="v6")


if __name__ == "__main__":
    main()
