"""Probe v41 (issue 13): the three seeds of a recipe as one policy. Probe v40 flew the
trained-on BC (`bc-more`) and a DAgger round from it (`more-dagger`) on 40 fresh scenes per
suite row, seeds 0-2, and its rule picked one recipe of the two. Seeds of one recipe share
their demos but not their initialisation or batches, so they may err on different unseen
scenes. Here `toolkit ensemble` joins the picked recipe's three seed runs into one policy
that flies the mean of their commands (three forward passes a step):

  ensemble-3   `toolkit ensemble` of probe v40's picked recipe, seeds 0, 1 and 2

It flies the first 60 scenes of every suite row, as probe v40 flew its members: `(seen)`
pools the first 20, `(fresh)` the other 40, which no pick has seen. Probe v12 tried an
ensemble of three DAgger chains from one BC run and found it below its best member (76%
against 78%); those members shared their BC weights.

Decided before the run, on the fresh held-out mean of rows:
- ensembling seeds is worth it if `ensemble-3` beats its members pooled (probe v40's, the
  same scenes) by at least 3 points and is not below its best member;
- then it replaces the shipped policy if it also beats the shipped recipe (probe v35's three
  seeds pooled) by at least 2 points and flies probe v27's bar: 82% fresh held-out and 90%
  fresh moved-start.
No held-out shape is trained on, and nothing is trained here.

    python -m experiments.probe_v41   # about 15 min on 2 cores past probe v40; it resumes
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

from experiments import probe_v19, probe_v28, probe_v40
from experiments.probes import probe_main
from experiments.results import heldout_mean, read_json, targets, with_minutes, write_probe_docs
from experiments.study import ROOT, SUITES, Scale, evaluate, toolkit
from toolkit.utils.errors import ConfigError

ARM = "ensemble-3"
SEED = 0  # the ensemble's label in out/eval; it has no seed of its own
V40_OUT = ROOT / "out" / "probe-v40"
DOCS = ROOT / "docs"
HELPS = 0.03  # fresh held-out over the members pooled (set before the run)
SHIP_GAIN = probe_v40.SHIP_GAIN  # ... and over the shipped recipe pooled
SHIPS, MOVED = probe_v40.SHIPS, probe_v40.MOVED


def picked(docs: Path) -> str:
    """The recipe probe v40's rule picked (its docs must say)."""
    pick = read_json(docs / "probe_v40.json").get("ships", {}).get("pick")
    if pick not in (probe_v40.ARM, probe_v40.DAGGER):
        raise ConfigError(f"docs/probe_v40.json names no picked recipe (got {pick!r})")
    return pick


def members(pick: str, s: Scale) -> list[Path]:
    """The picked recipe's seed runs, where probe v40 left them."""
    if pick == probe_v40.ARM:
        return [probe_v40.RUNS / f"{pick}-s{k}" for k in probe_v40.SEEDS]
    return [V40_OUT / f"{pick}-s{k}-r{len(s.rounds)}" for k in probe_v40.SEEDS]


def run_probe(out: Path, s: Scale, workers: int) -> None:
    ens = out / ARM
    if not (ens / "config.json").exists():
        toolkit(out, "ensemble", *map(str, members(picked(DOCS), s)), "--out", str(ens))
    wide = replace(s, eval_episodes=probe_v19.episodes(s))
    evaluate(out, ARM, SEED, str(ens), SUITES, wide, workers)


def write_probe(out: Path, docs: Path, s: Scale) -> Path:
    pick = picked(docs)
    v40, v19 = read_json(docs / "probe_v40.json"), read_json(docs / "probe_v19.json")
    split = probe_v28.split(out, s, ARM)
    parts = {k.replace(f"{ARM}-s{SEED} ", f"{ARM} "): p for k, p in split.items()
             if k.startswith(f"{ARM}-s")}  # fmt: skip
    _, recipe = probe_v40.shipped_recipe(docs)
    mine = {f"{pick} ({part})": v40["arms"][f"{pick} ({part})"] for part in ("seen", "fresh")}
    table = mine | parts | ({f"{probe_v40.SHIPPED_RECIPE} (fresh)": recipe} if recipe else {})
    lines = [
        "# Probe v41: three seeds as one policy",
        "",
        "Written by `python -m experiments.probe_v41` from a real run on a 2-core CPU.",
        "",
        f"`{ARM}` is `toolkit ensemble` of probe v40's picked recipe, `{pick}`, on seeds 0, 1 "
        f"and 2: one policy flying the mean of their commands. `{pick}` is its members "
        "pooled, on the same scenes (probe v40's). All fly the first "
        f"{probe_v19.episodes(s)} scenes of every suite row: `(seen)` pools the first "
        f"{probe_v19.seen(s)}, `(fresh)` the others. `{probe_v40.SHIPPED_RECIPE}` is the "
        "shipped policy's recipe on seeds 0-2 (probe v35's), `shipped` the policy shipped "
        "before it (probe v11's) and `straight` the obstacle-blind line (probe v19's). "
        "Success (Wilson 95% interval). **Bold**: better than the obstacle-blind line on the "
        "same scenes; *(≤ straight)*: not.",
        "",
        *probe_v19.beside(table, v19.get("arms", {})),
    ]
    data: dict = {"arms": parts, "pick": pick}
    fresh = parts.get(f"{ARM} (fresh)")
    if fresh is not None:
        ens = heldout_mean(fresh["rows"])
        pooled = heldout_mean(mine[f"{pick} (fresh)"]["rows"])
        seeds = {int(k): x for k, x in v40["fresh_by_seed"][pick].items()}
        best = max(seeds.values())
        helps = ens - pooled >= HELPS - 1e-9 and ens >= best - 1e-9
        gain = ens - heldout_mean(recipe["rows"]) if recipe else float("nan")
        bar = ens >= SHIPS and fresh["rows"].get("moved-start", {}).get("success_rate", 0) >= MOVED
        ship = helps and gain >= SHIP_GAIN - 1e-9 and bar
        data |= {"fresh": ens, "members_pooled": pooled, "members_by_seed": seeds,
                 "helps": helps, "gain_over_recipe": gain, "bar": bar, "ship": ship}  # fmt: skip
        each = ", ".join(f"{100 * seeds[k]:.0f}%" for k in sorted(seeds))
        lines += [
            f"Fresh held-out mean of rows: `{ARM}` {100 * ens:.1f}%, its members {each} "
            f"(pooled {100 * pooled:.1f}%), the `{probe_v40.SHIPPED_RECIPE}` "
            f"{100 * (ens - gain):.1f}%.",
            "",
            f"The rule set before the run: ensembling seeds is worth it if `{ARM}` beats its "
            f"members pooled by at least {100 * HELPS:.0f} points and is not below its best "
            f"member. It is {100 * (ens - pooled):+.1f} points over them and "
            f"{100 * (ens - best):+.1f} over the best: ensembling "
            f"{'is worth it' if helps else 'is not worth it'}. It would replace the shipped "
            f"policy if it were also at least {100 * SHIP_GAIN:.0f} points over the "
            f"`{probe_v40.SHIPPED_RECIPE}` ({100 * gain:+.1f}) and flew probe v27's bar "
            f"({100 * SHIPS:.0f}% fresh held-out, {100 * MOVED:.0f}% fresh moved-start: "
            f"{'flies it' if bar else 'misses it'}): it "
            f"{'replaces the shipped policy' if ship else 'is not shipped'}.",
        ]
        straight = v19.get("arms", {}).get("straight (fresh)")
        if straight:
            lines += ["", f"The issue's targets for `dagger`, on `{ARM}`'s fresh scenes:", "",
                      *targets(fresh["rows"], straight["rows"])]  # fmt: skip
    with_minutes(out, lines, data)
    return write_probe_docs(docs, "probe_v41", lines, data)


def main() -> None:
    probe_main(__doc__, run_probe, write_probe, ROOT / "out" / "probe-v41", scale="v6")


if __name__ == "__main__":
    main()
