"""Probe v40 (issue 13): does DAgger add on top of training on, and does the trained-on
recipe fly better than the shipped one where no pick has looked? Probe v38 adopted training
BC on (study v6's `bc-sK`, 8000 more steps on its own 800 flights: 85% held-out on each
seed, against `bc`'s 80% pooled and `dagger`'s 79%), judged on the first 20 scenes per
suite row. Here, on seeds 0-2:

  bc-more      probe v38's runs as they are (under out/probe-v37)
  more-dagger  study v6's DAgger round from each `bc-more` run, unchanged (2 iterations of
               30 learner flights on `cylinders`, +1 m fallback radius per iteration, 1000
               updates at 1e-4, relabelled by the 0.35 m expert)

Both fly the first 60 scenes of every suite row, as probe v35 flew the shipped policy's
recipe on seeds 0-2 (its `dagger-x4-v35-it2`, `shipped recipe` here): `(seen)` pools the
first 20, `(fresh)` the other 40, which no pick has seen.

Decided before the run, on the fresh held-out mean of rows:
- DAgger adds on top of training on if `more-dagger` beats `bc-more` on at least two of the
  three seeds and by at least 3 points pooled;
- the recipe that wins that rule (`more-dagger` if DAgger adds, else `bc-more`) replaces the
  shipped policy's if it beats the shipped recipe (probe v35's seeds) on at least two of the
  three seeds and by at least 2 points pooled, and its seed 0 (fixed now, not picked from
  the three) flies probe v27's bar: 82% fresh held-out and 90% fresh moved-start. Its seed-0
  run would then be shipped.
No held-out shape is trained on.

    python -m experiments.probe_v40   # about 6 min per seed for `bc-more`, 25 for DAgger

The `bc-more` runs and demos are probe v38's and study v6's; on a fresh machine they are
trained again (about 70 min per seed).
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

from experiments import probe_v19, probe_v28
from experiments.probe_v37 import CONTROL, train_on
from experiments.probes import probe_main
from experiments.results import (
    heldout_mean,
    read_json,
    rule_line,
    seed_verdict,
    targets,
    with_minutes,
    write_probe_docs,
)
from experiments.study import (
    ROOT,
    SUITES,
    Scale,
    collect_demos,
    dagger_rounds,
    demo_parts,
    evaluate,
    pretrain,
)

ARM, DAGGER = CONTROL, "more-dagger"
SHIPPED_RECIPE = "shipped recipe"
SEEDS = (0, 1, 2)
STUDY_OUT = ROOT / "out" / "study-v6"  # the study's BC runs and demos
RUNS = ROOT / "out" / "probe-v37"  # the `bc-more` runs (probe v38's)
DAGGER_GAIN = 0.03  # fresh held-out that DAgger must add, pooled (set before the run)
SHIP_GAIN = 0.02  # ... and that the winner must add over the shipped recipe
SHIPS, MOVED = 0.82, 0.90  # probe v27's bar for a new shipped policy, on its seed 0


def run_probe(out: Path, s: Scale, workers: int, seeds: tuple[int, ...] = SEEDS) -> None:
    w = ["--workers", str(workers)]
    demos = collect_demos(STUDY_OUT, "demos", demo_parts(s), s, w)
    wide = flights(s)
    more = {}
    for seed in seeds:  # every `bc-more` flies first: it is the cheap half
        bc = pretrain(STUDY_OUT, STUDY_OUT / f"bc-s{seed}", demos, s, seed)
        more[seed] = train_on(out, RUNS / f"{ARM}-s{seed}", bc, demos, s, seed)
        evaluate(out, ARM, seed, str(more[seed]), SUITES, wide, workers)
    for seed in seeds:
        run = dagger_rounds(out, more[seed], demos, s, seed, w, name=DAGGER)
        evaluate(out, DAGGER, seed, str(run), SUITES, wide, workers)


def flights(s: Scale) -> Scale:
    """`s` evaluating probe v19's scenes per row: the seen ones, then fresh ones."""
    return replace(s, eval_episodes=probe_v19.episodes(s))


def fresh_means(parts: dict, arm: str) -> dict[int, float]:
    """Seed -> `arm`'s fresh held-out mean, from `probe_v28.split`'s parts."""
    fresh = [k for k in parts if k.startswith(f"{arm}-s") and k.endswith("(fresh)")]
    return {int(k.split(" ")[0].rsplit("-s", 1)[1]): heldout_mean(parts[k]["rows"]) for k in fresh}


def shipped_recipe(docs: Path) -> tuple[dict[int, float], dict]:
    """Probe v35's seeds of the shipped policy's recipe: seed -> fresh held-out mean, and
    its fresh rows pooled over the three seeds."""
    v35 = read_json(docs / "probe_v35.json")
    by_seed = {int(k): x for k, x in v35.get("fresh_by_seed", {}).items()}
    return by_seed, v35.get("pooled_fresh", {}).get("round 1, 3 seeds (fresh)", {})


def verdict(parts: dict, arm: str, other: str, against: tuple[dict, dict], seeds: list[int],
            gain: float):  # fmt: skip
    """`seed_verdict` on the fresh scenes: `arm` (one of `parts`' arms) against `other`,
    given as `against`: its fresh held-out means by seed and its fresh rows pooled."""
    by_seed, rows = against
    mean = {arm: fresh_means(parts, arm), other: by_seed}
    n = len(seeds)
    pooled = {f"{arm} ({n} seeds)": parts[f"{arm} (fresh)"], f"{other} ({n} seeds)": rows}
    return seed_verdict(mean, pooled, arm, other, seeds, SEEDS, gain)


def decide_against_bc_more(
    parts: dict,
    arm: str,
    v40: dict,
    seeds: list[int],
    gain: float,
    what: str,
    docs: Path,
    v19_arms: dict,
) -> tuple[dict, list[str]]:
    """A probe's rule against `bc-more` on the fresh scenes, as data and lines: the verdict
    (under "adds") and its sentence, then, once adopted, the check against the shipped
    recipe (under "ships"). Nothing before any seed has run."""
    if not seeds:
        return {}, []
    against = ({int(k): x for k, x in v40["fresh_by_seed"][ARM].items()},
               v40["arms"][f"{ARM} (fresh)"])  # fmt: skip
    adds = verdict(parts, arm, ARM, against, seeds, gain)
    data = {"adds": adds}
    lines = ["", rule_line(adds, arm, f"`{ARM}`", seeds, SEEDS, gain, what,
                           yes="is worth adopting.", no="is not adopted.")]  # fmt: skip
    if adds["adopt"]:
        data["ships"], more = ship_check(parts, arm, docs, seeds, v19_arms)
        lines += more
    return data, lines


def arm_of(parts: dict, arm: str) -> tuple[dict, dict]:
    """One of `parts`' arms as `verdict`'s `against`."""
    return fresh_means(parts, arm), parts[f"{arm} (fresh)"]


def beside_bc_more(parts: dict, arm: str, v40: dict, recipe_rows: dict) -> dict:
    """The pooled rows a probe against `bc-more` tables: `bc-more`'s seen and fresh ones
    (`v40`: probe v40's record), `arm`'s pooled ones and the shipped recipe's fresh ones."""
    base = {f"{ARM} ({p})": v40["arms"][f"{ARM} ({p})"] for p in ("seen", "fresh")}
    pooled = base | {k: p for k, p in parts.items() if not k.startswith(f"{arm}-s")}
    if recipe_rows:
        pooled[f"{SHIPPED_RECIPE} (fresh)"] = recipe_rows
    return pooled


def ship_check(
    parts: dict, pick: str, docs: Path, ran: list[int], v19: dict, when: str = "the run"
):
    """Whether `pick` (one of `parts`' arms, flown on seeds `ran`) replaces the shipped
    policy: it beats the shipped recipe by the rule and its seed 0 flies probe v27's bar.
    Returns the verdict (None before any seed) and the lines that say so, with the issue's
    targets on `pick`'s fresh scenes against probe v19's straight line (`v19`: its arms).
    `when`: what the rule was set before."""
    recipe = shipped_recipe(docs)
    ships = verdict(parts, pick, SHIPPED_RECIPE, recipe, ran, SHIP_GAIN) if ran else None
    zero = parts.get(f"{pick}-s0 (fresh)", {}).get("rows", {})
    bar = bool(zero) and heldout_mean(zero) >= SHIPS and zero.get("moved-start", {}).get(
        "success_rate", 0.0) >= MOVED  # fmt: skip
    lines = []
    if ships is not None:
        ships |= {"pick": pick, "seed0_bar": bar, "ship": ships["adopt"] and bar}
        rule = rule_line(ships, pick, f"the `{SHIPPED_RECIPE}`", ran, SEEDS, SHIP_GAIN,
                         f"`{pick}`", when, "beats it,", "does not beat it,")  # fmt: skip
        end = "replaces the shipped policy" if ships["ship"] else "is not shipped"
        lines += ["", f"{rule} and its seed 0 {'flies' if bar else 'misses'} probe v27's "
                  f"bar ({100 * SHIPS:.0f}% fresh held-out, {100 * MOVED:.0f}% fresh "
                  f"moved-start): its seed-0 run {end}."]  # fmt: skip
    straight = v19.get("straight (fresh)")
    if straight and f"{pick} (fresh)" in parts:
        lines += ["", f"The issue's targets for `dagger`, on `{pick}`'s fresh scenes "
                  "pooled over the seeds:", "",
                  *targets(parts[f"{pick} (fresh)"]["rows"], straight["rows"])]  # fmt: skip
    return ships, lines


def write_probe(out: Path, docs: Path, s: Scale) -> Path:
    parts = probe_v28.split(out, s, ARM) | probe_v28.split(out, s, DAGGER)
    v19 = read_json(docs / "probe_v19.json").get("arms", {})
    recipe, recipe_rows = shipped_recipe(docs)
    pooled = {k: p for k, p in parts.items() if not k.startswith((f"{ARM}-s", f"{DAGGER}-s"))}
    if recipe_rows:
        pooled[f"{SHIPPED_RECIPE} (fresh)"] = recipe_rows
    lines = [
        "# Probe v40: DAgger on top of training on, on fresh scenes",
        "",
        "Written by `python -m experiments.probe_v40` from a real run on a 2-core CPU.",
        "",
        f"`{ARM}` is probe v38's: study v6's BC run on each seed trained on for 8000 more "
        f"steps on its own 800 flights. `{DAGGER}` is study v6's DAgger round from it. Both "
        f"fly the first {probe_v19.episodes(s)} scenes of every suite row: `(seen)` pools the "
        f"first {probe_v19.seen(s)}, `(fresh)` the others; pooled over the seeds each ran. "
        f"`{SHIPPED_RECIPE}` is the shipped policy's recipe on seeds 0-2 (probe v35's round "
        "1), `shipped` the policy shipped before it (probe v11's) and `straight` the "
        "obstacle-blind line (probe v19's, on the same scenes). Success (Wilson 95% "
        "interval). **Bold**: better than the obstacle-blind line on the same scenes; "
        "*(≤ straight)*: not.",
        "",
        *probe_v19.beside(pooled, v19),
    ]
    more, dag = fresh_means(parts, ARM), fresh_means(parts, DAGGER)
    data: dict = {"arms": parts, "fresh_by_seed": {ARM: more, DAGGER: dag, SHIPPED_RECIPE: recipe}}
    lines += ["Fresh held-out mean of rows, seed by seed:", "",
              f"| seed | {ARM} | {DAGGER} | {SHIPPED_RECIPE} |", "|---|---|---|---|"]  # fmt: skip
    cell = lambda m, k: f"{100 * m[k]:.0f}%" if k in m else "–"  # noqa: E731
    for k in SEEDS:
        lines.append(f"| {k} | {cell(more, k)} | {cell(dag, k)} | {cell(recipe, k)} |")
    seeds = sorted(set(more) & set(dag))
    adds = verdict(parts, DAGGER, ARM, arm_of(parts, ARM), seeds, DAGGER_GAIN) if seeds else None
    if adds is not None:
        data["dagger_adds"] = adds
        lines += ["", rule_line(adds, DAGGER, f"`{ARM}`", seeds, SEEDS, DAGGER_GAIN,
                                "DAgger on top of training on", yes="adds.",
                                no="does not add.")]  # fmt: skip
    if adds is not None and len(seeds) == len(SEEDS):
        pick = DAGGER if adds["adopt"] else ARM
        ships, more = ship_check(parts, pick, docs, sorted(fresh_means(parts, pick)), v19)
        if ships is not None:
            data["ships"] = ships
        lines += more
    with_minutes(out, lines, data)
    return write_probe_docs(docs, "probe_v40", lines, data)


def main() -> None:
    probe_main(__doc__, run_probe, write_probe, ROOT / "out" / "probe-v40", SEEDS, scale="v6")


if __name__ == "__main__":
    main()
