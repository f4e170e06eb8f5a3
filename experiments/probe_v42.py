"""Probe v42 (issue 13): a training family that asks for long detours. Every annealed recipe
now flies about 85% of the fresh held-out scenes (probes v40, v41), and the seeds of
`bc-more` fail the same `walls` scenes: those where the expert's path is longest, a gap
far off the straight line. Nothing in `columns` or `cylinders` asks for that, since
independent placement seldom blocks the line for more than a column's width. `groves`
(`toolkit/sim/groves.py`) keeps the training shape, upright grounded cylinders, but places
them as trees and posts stand: rows with one or two gaps or none, clumps, and scattered
columns. It is a widening of the arrangement, not of the shape; walls' slabs are never
trained on. Here, on seeds 0-2:

  bc-groves  study v6's `bc-sK`, then 8000 more BC steps (cosine from 2e-4, the last step's
             weights kept) on 1200 flights: study v6's 800 and 400 DART flights of `groves`
             (collect seeds 0-3, the same expert and noise)

against probe v40's `bc-more`, the same 8000 steps on the 800 alone (probe v37's 1600
flights of `columns` and `cylinders` flew no better than those 800: more of the same data
is not what is tried here). `bc-groves` flies the first 60 scenes of every suite row, as
`bc-more` did: `(seen)` pools the first 20, `(fresh)` the other 40, which no pick has seen.

Decided before the run, on the fresh scenes:
- the groves flights are worth adopting if `bc-groves` beats `bc-more` on the held-out mean
  of rows on at least two of the three seeds and by at least 3 points pooled, and pooled
  over the seeds its held-out mean without `walls` is at most 2 points below `bc-more`'s
  (a gain on walls alone would be a copy of walls, not generalisation);
- then it replaces the shipped policy if it also beats the shipped recipe (probe v35's
  seeds) on at least two seeds and by at least 2 points pooled, and its seed 0 flies probe
  v27's bar (82% fresh held-out, 90% fresh moved-start).
No held-out shape is trained on.

    python -m experiments.probe_v42   # about 20 min of demos, then about 30 min per seed
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

from experiments import probe_v19, probe_v28, probe_v40
from experiments.probe_v37 import LR, STEPS, train_on
from experiments.probes import probe_main
from experiments.results import (
    heldout_mean,
    read_json,
    rule_line,
    targets,
    with_minutes,
    write_probe_docs,
)
from experiments.study import (
    ROOT,
    SUITES,
    Scale,
    collect_demos,
    demo_parts,
    evaluate,
    pretrain,
    toolkit,
)

ARM, BASE = "bc-groves", probe_v40.ARM
SEEDS = (0, 1, 2)
NEW_PARTS = tuple(("groves", k) for k in range(4))
STUDY_OUT = ROOT / "out" / "study-v6"  # the study's BC runs and demos
GAIN = 0.03  # fresh held-out that the groves flights must add, pooled (set before the run)
ELSEWHERE = 0.02  # ... and how far the held-out mean without walls may fall, pooled
WALLS = "heldout/walls"


def run_probe(out: Path, s: Scale, workers: int, seeds: tuple[int, ...] = SEEDS) -> None:
    w = ["--workers", str(workers)]
    demos = collect_demos(STUDY_OUT, "demos", demo_parts(s), s, w)
    new = collect_demos(out, "demos-new", NEW_PARTS, s, w)
    wide = out / "demos-wide"
    if not (wide / "meta" / "info.json").exists():
        toolkit(out, "dataset", "merge", str(wide), str(demos), str(new))
    flights = replace(s, eval_episodes=probe_v19.episodes(s))
    for seed in seeds:  # seed by seed, so a stopped probe has whole seeds
        bc = pretrain(STUDY_OUT, STUDY_OUT / f"bc-s{seed}", demos, s, seed)
        run = train_on(out, out / f"{ARM}-s{seed}", bc, wide, s, seed)
        evaluate(out, ARM, seed, str(run), SUITES, flights, workers)


def without_walls(rows: dict) -> float:
    return heldout_mean({k: r for k, r in rows.items() if k != WALLS})


def write_probe(out: Path, docs: Path, s: Scale) -> Path:
    parts = probe_v28.split(out, s, ARM)
    v40, v19 = read_json(docs / "probe_v40.json"), read_json(docs / "probe_v19.json")
    recipe, recipe_rows = probe_v40.shipped_recipe(docs)
    pooled = probe_v40.beside_bc_more(parts, ARM, v40, recipe_rows)
    expert = _expert(out)
    lines = [
        "# Probe v42: a training family that asks for long detours",
        "",
        "Written by `python -m experiments.probe_v42` from a real run on a 2-core CPU.",
        "",
        f"`{ARM}` is study v6's BC run on each seed trained on for {STEPS} more steps of 64 "
        f"(cosine from {LR:g}, the last step's weights) on 1200 flights: study v6's 800 and "
        f"400 of `groves` (upright columns in rows and clumps; the expert flew {expert}). "
        f"`{BASE}` is the same steps on the 800 alone (probe v40's flights). Both fly the "
        f"first {probe_v19.episodes(s)} scenes of every suite row: `(seen)` pools the first "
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
    data: dict = {"arms": parts, "fresh_by_seed": {ARM: mine, BASE: theirs}}
    head = f"| seed | {ARM} | {BASE} | {probe_v40.SHIPPED_RECIPE} |"
    lines += ["Fresh held-out mean of rows, seed by seed (without walls in brackets):", "",
              head, "|---|---|---|---|"]  # fmt: skip
    cell = lambda m, k: f"{100 * m[k]:.0f}%" if k in m else "–"  # noqa: E731
    for k in SEEDS:
        bare = parts.get(f"{ARM}-s{k} (fresh)")
        note = f" ({100 * without_walls(bare['rows']):.0f}%)" if bare else ""
        bare_base = v40["arms"].get(f"{BASE}-s{k} (fresh)")
        note_base = f" ({100 * without_walls(bare_base['rows']):.0f}%)" if bare_base else ""
        lines.append(f"| {k} | {cell(mine, k)}{note} | {cell(theirs, k)}{note_base} | "
                     f"{cell(recipe, k)} |")  # fmt: skip
    seeds = sorted(mine)
    against = (theirs, v40["arms"][f"{BASE} (fresh)"])
    adds = probe_v40.verdict(parts, ARM, BASE, against, seeds, GAIN) if seeds else None
    if adds is not None:
        drop = without_walls(against[1]["rows"]) - without_walls(
            parts[f"{ARM} (fresh)"]["rows"])  # fmt: skip
        adds |= {"drop_without_walls": drop, "adopt": adds["adopt"] and drop <= ELSEWHERE + 1e-9}
        data["groves_adds"] = adds
        rule = rule_line(adds, ARM, f"`{BASE}`", seeds, SEEDS, GAIN,
                         "the groves flights", yes="are worth adopting.",
                         no="are not adopted.")  # fmt: skip
        lines += ["", f"{rule} The second half of the rule: without walls its fresh held-out "
                  f"mean is {100 * drop:.1f} points below `{BASE}`'s (at most "
                  f"{100 * ELSEWHERE:.0f} allowed)."]  # fmt: skip
    if adds is not None and adds["adopt"]:
        ships = probe_v40.verdict(parts, ARM, probe_v40.SHIPPED_RECIPE, (recipe, recipe_rows),
                                  seeds, probe_v40.SHIP_GAIN)  # fmt: skip
        zero = parts.get(f"{ARM}-s0 (fresh)", {}).get("rows", {})
        bar = bool(zero) and heldout_mean(zero) >= probe_v40.SHIPS and zero.get(
            "moved-start", {}).get("success_rate", 0.0) >= probe_v40.MOVED  # fmt: skip
        if ships is not None:
            ship = ships["adopt"] and bar
            data["ships"] = ships | {"seed0_bar": bar, "ship": ship}
            rule = rule_line(ships, ARM, f"the `{probe_v40.SHIPPED_RECIPE}`", seeds, SEEDS,
                             probe_v40.SHIP_GAIN, f"`{ARM}`", yes="beats it,",
                             no="does not beat it,")  # fmt: skip
            end = "its seed-0 run replaces the shipped policy" if ship else "it is not shipped"
            lines += ["", f"{rule} and its seed 0 {'flies' if bar else 'misses'} probe v27's "
                      f"bar: {end}."]  # fmt: skip
    straight = v19.get("arms", {}).get("straight (fresh)")
    if straight and f"{ARM} (fresh)" in parts:
        lines += ["", f"The issue's targets for `dagger`, on `{ARM}`'s fresh scenes pooled "
                  "over the seeds:", "", *targets(parts[f"{ARM} (fresh)"]["rows"],
                                                  straight["rows"])]  # fmt: skip
    with_minutes(out, lines, data)
    return write_probe_docs(docs, "probe_v42", lines, data)


def _expert(out: Path) -> str:
    """The expert's success over the groves attempts, from each part's collect.json."""
    won = attempts = 0
    for family, seed in NEW_PARTS:
        path = out / (f"demos-{family}" if seed == 0 else f"demos-{family}-seed{seed}")
        done = read_json(path / "collect.json").get("complete", {})
        won += done.get("outcomes", {}).get("success", 0)
        attempts += done.get("attempts", 0)
    return f"{won} of its {attempts} attempts" if attempts else "flights not found"


def main() -> None:
    probe_main(__doc__, run_probe, write_probe, ROOT / "out" / "probe-v42", SEEDS, scale="v6")


if __name__ == "__main__":
    main()
