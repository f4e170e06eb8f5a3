"""Probe v43 (issue 13): a wider camera. Probes v40-v42 left the same `walls` scenes failed
by every seed, whatever the data, DAgger, ensemble or training arrangement, and
`walls_view` found why that may be: the env holds the camera facing the goal, 90 degrees
across, and 3 m short of a wall the nearest gap of 7 of those 13 scenes lies past the
view's 45-degree edge (2 of 13 past 60 degrees). Here the camera is 120 degrees across
(`toolkit collect --hfov-deg 120`; the run records it and every evaluation flies through
it), on seeds 0-2:

  bc-wide  study v6's `bc-sK` (trained through the 90-degree camera), then 8000 more BC
           steps (cosine from 2e-4, the last step's weights kept) on study v6's 800
           flights re-flown through the 120-degree camera: the same collect seeds, expert
           and noise, so the same states with other pixels

against probe v40's `bc-more`, the same 8000 steps on the same flights through the
90-degree camera. Only the frames of the last 8000 steps differ, so a wide camera trained
from scratch might do better than this; a fine-tune onto it is what fits one session.
`bc-wide` flies the first 60 scenes of every suite row, as `bc-more` did: `(seen)` pools
the first 20, `(fresh)` the other 40, which no pick has seen.

Decided before the run, on the fresh scenes:
- the wide camera is worth adopting if `bc-wide` beats `bc-more` on the held-out mean of
  rows on at least two of the three seeds and by at least 3 points pooled;
- then it replaces the shipped policy if it also beats the shipped recipe (probe v35's
  seeds) on at least two seeds and by at least 2 points pooled, and its seed 0 flies probe
  v27's bar (82% fresh held-out, 90% fresh moved-start).
Reported beside the rule, not part of it: the walls row, and how many of the 13 walls
scenes that every `bc-more` seed failed `bc-wide` flies. No held-out shape is trained on.

    python -m experiments.probe_v43   # about 25 min of demos, then about 25 min per seed
"""

from __future__ import annotations

from pathlib import Path

from experiments import probe_v19, probe_v28, probe_v40, walls_view
from experiments.probe_v37 import LR, STEPS, train_on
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

ARM, BASE = "bc-wide", probe_v40.ARM
SEEDS = (0, 1, 2)
HFOV = 120.0  # degrees across: 2 of the 13 hard walls scenes' gaps lie past it 3 m short
STUDY_OUT = ROOT / "out" / "study-v6"  # the study's BC runs and demos
V40_EVAL = walls_view.V40_EVAL  # `bc-more`'s evaluations: the walls scenes it always fails
GAIN = 0.03  # fresh held-out that the wide camera must add, pooled (set before the run)


def run_probe(out: Path, s: Scale, workers: int, seeds: tuple[int, ...] = SEEDS) -> None:
    w = ["--workers", str(workers)]
    demos = collect_demos(STUDY_OUT, "demos", demo_parts(s), s, w)
    wide = collect_demos(out, "demos-wide", demo_parts(s), s, w, hfov_deg=HFOV)
    flights = probe_v40.flights(s)
    for seed in seeds:  # seed by seed, so a stopped probe has whole seeds
        bc = pretrain(STUDY_OUT, STUDY_OUT / f"bc-s{seed}", demos, s, seed)
        run = train_on(out, out / f"{ARM}-s{seed}", bc, wide, s, seed)
        evaluate(out, ARM, seed, str(run), SUITES, flights, workers)


def hard_walls(out: Path, seeds: list[int]) -> dict:
    """Of the walls scenes every `bc-more` seed failed (probe v40), how many `bc-wide`
    flies on some seed and on every seed."""
    hard = walls_view.failed_everywhere(V40_EVAL)
    return walls_view.flown_of(hard, out / "eval", ARM, seeds, "probe-v43")


def write_probe(out: Path, docs: Path, s: Scale) -> Path:
    parts = probe_v28.split(out, s, ARM)
    v40, v19 = read_json(docs / "probe_v40.json"), read_json(docs / "probe_v19.json")
    recipe, recipe_rows = probe_v40.shipped_recipe(docs)
    pooled = probe_v40.beside_bc_more(parts, ARM, v40, recipe_rows)
    lines = [
        "# Probe v43: a wider camera",
        "",
        "Written by `python -m experiments.probe_v43` from a real run on a 2-core CPU.",
        "",
        f"`{ARM}` is study v6's BC run on each seed (90-degree camera) trained on for {STEPS} "
        f"more steps of 64 (cosine from {LR:g}, the last step's weights) on study v6's 800 "
        f"flights re-flown through a camera {HFOV:g} degrees across (the same states, other "
        f"pixels); it flies through that camera. `{BASE}` is the same steps on the same "
        "flights through the 90-degree camera (probe v40's). Both fly the first "
        f"{probe_v19.episodes(s)} scenes of every suite row: `(seen)` pools the first "
        f"{probe_v19.seen(s)}, `(fresh)` the others; pooled over the seeds each ran. "
        f"`{probe_v40.SHIPPED_RECIPE}` is the shipped policy's recipe on seeds 0-2 (probe "
        "v35's), `shipped` the policy shipped before it (probe v11's) and `straight` the "
        "obstacle-blind line (probe v19's, on the same scenes). Success (Wilson 95% "
        "interval). **Bold**: better than the obstacle-blind line on the same scenes; "
        "*(≤ straight)*: not.",
        "",
        *probe_v19.beside(pooled, v19.get("arms", {})),
    ]
    mine = probe_v40.fresh_means(parts, ARM)
    theirs = {int(k): x for k, x in v40["fresh_by_seed"][BASE].items()}
    data: dict = {"hfov_deg": HFOV, "arms": parts, "fresh_by_seed": {ARM: mine, BASE: theirs}}
    lines += ["Fresh held-out mean of rows, seed by seed:", "",
              f"| seed | {ARM} | {BASE} | {probe_v40.SHIPPED_RECIPE} |",
              "|---|---|---|---|"]  # fmt: skip
    cell = lambda m, k: f"{100 * m[k]:.0f}%" if k in m else "–"  # noqa: E731
    for k in SEEDS:
        lines.append(f"| {k} | {cell(mine, k)} | {cell(theirs, k)} | {cell(recipe, k)} |")
    seeds = sorted(mine)
    if seeds:
        data["hard_walls"] = hard = hard_walls(out, seeds)
        some, every = hard["flown_by_some"], hard["flown_by_all"]
        lines += ["", f"Of the {hard['scenes']} walls scenes (of the first 60) that every "
                  f"`{BASE}` seed failed, `{ARM}` flies {some} on at least one of its "
                  f"{hard['seeds']} seeds and {every} on all."]  # fmt: skip
    decided, more = probe_v40.decide_against_bc_more(
        parts, ARM, v40, seeds, GAIN, f"the {HFOV:g}-degree camera", docs, v19.get("arms", {})
    )
    if "adds" in decided:
        data["wide_adds"] = decided["adds"]
    if "ships" in decided:
        data["ships"] = decided["ships"]
    lines += more
    with_minutes(out, lines, data)
    return write_probe_docs(docs, "probe_v43", lines, data)


def main() -> None:
    probe_main(__doc__, run_probe, write_probe, ROOT / "out" / "probe-v43", SEEDS, scale="v6")


if __name__ == "__main__":
    main()
