"""Probe v31 (issue 13): the shipped recipe on a third seed.
The shipped policy is seed 0's DAgger round 1 of its recipe (probe v11). That recipe has run
on two seeds only, each layout: round 1 flew 77% and 70% held-out on seeds 0 and 1 on the
20 seen scenes per row (probe v11), and 74% and 73% channels-last (probe v25, the code's
layout since). A user who reruns the recipe gets another seed, so here it runs, unchanged,
on seed 2:

  bc-v31      probe v10's `bc-taut-wide` recipe (6000 steps, cosine rate from 3e-4, the
              100 `columns` + 100 `cylinders` DART flights, velocity-free labels from the
              0.35 m expert), BC seed 2
  dagger-v31  round 1 of the shipped policy's DAgger (2 iterations of 30 learner flights on
              `cylinders`, +1 m per iteration, 1000 updates, relabelled at 0.35 m) from it,
              DAgger seed 2

Round 1 flies the first 60 scenes of every suite row, as probe v19 flew the shipped policy
and the straight line (`(fresh)`: the 40 that no pick has seen); BC flies the first 20,
after it. Decided before the run: round 1 would replace the shipped policy (at a later
shipping step) only at 82% fresh held-out with 90% fresh moved-start, probe v27's rule.

    python -m experiments.probe_v31   # about 40 min on 2 cores; it resumes
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

from experiments import probe_v10, probe_v12, probe_v13, probe_v19, probe_v28
from experiments.probes import probe_main
from experiments.results import (
    compute_spent,
    heldout_mean,
    minutes_line,
    read_json,
    write_probe_docs,
)
from experiments.study import ROOT, SUITES, Scale, dagger_rounds, evaluate
from experiments.study import pretrain as run_pretrain

BC_ARM = "bc-v31"
DAGGER = "dagger-v31"
SEEDS = (2,)  # the recipe's seeds 0 and 1 ran in probes v11 and v25
SHIPS, MOVED = 0.82, 0.90  # fresh held-out and moved-start that would replace (probe v27's)


def run_probe(out: Path, s: Scale, workers: int, seeds: tuple[int, ...] = SEEDS) -> None:
    run_seeds(out, s, workers, seeds, BC_ARM, DAGGER)


def run_seeds(
    out: Path,
    s: Scale,
    workers: int,
    seeds: tuple[int, ...],
    bc_arm: str,
    dagger: str,
    flags: tuple[str, ...] = (),
    retrain: tuple[str, ...] = (),
    demos: Path | None = None,
    bc_steps: int | None = None,
) -> None:
    """The shipped recipe with BC's extra `flags` (and DAgger's retraining's, `retrain`):
    each seed's round 1 on the first `probe_v19.episodes` scenes per row, evaluated before
    the next seed trains; the BCs on the seen scenes last. `demos` and `bc_steps` replace
    the recipe's (probe v10's 200 wide flights, 6000 steps)."""
    w = ["--workers", str(workers)]
    demos = demos or probe_v13.wide_demos(out, s, w)
    steps = bc_steps or probe_v10.wide_steps(s)
    recipe = replace(s, bc_steps=steps, bc_schedule="cosine")
    chain = probe_v12.chain_scale(s, (probe_v13.round_one(s),))
    wide = replace(s, eval_episodes=probe_v19.episodes(s))
    bcs = {}
    for seed in seeds:
        bcs[seed] = run_pretrain(out, out / f"{bc_arm}-s{seed}", demos, recipe, seed, *flags)
        run = dagger_rounds(out, bcs[seed], demos, chain, seed, w, name=dagger, extra=retrain)
        evaluate(out, dagger_arm(s, dagger), seed, str(run), SUITES, wide, workers)
    for seed, bc in bcs.items():
        evaluate(out, bc_arm, seed, str(bc), SUITES, s, workers)


def dagger_arm(s: Scale, dagger: str = DAGGER) -> str:
    return f"{dagger}-it{s.rounds[0].iterations}"


def seed_means(docs: Path) -> dict[str, dict[str, float]]:
    """Round 1's held-out mean on the seen scenes, seed by seed, in the earlier runs."""
    v11 = read_json(docs / "probe_v11.json").get("by_seed", {}).get("dagger-wide-it2", {})
    v25 = read_json(docs / "probe_v25.json").get("heldout_by_seed", {}).get("dagger-v25-it2", {})
    return {"probe v11 (default layout)": v11, "probe v25 (channels-last)": v25}


def write_probe(out: Path, docs: Path, s: Scale) -> Path:
    arm = dagger_arm(s)
    parts = {k: p for k, p in probe_v28.split(out, s, arm).items() if k.startswith(f"{arm}-s")}
    v19 = read_json(docs / "probe_v19.json").get("arms", {})
    lines = [
        "# Probe v31: the shipped recipe on a third seed",
        "",
        "Written by `python -m experiments.probe_v31` from a real run on a 2-core CPU.",
        "",
        f"`{BC_ARM}` is probe v10's `{probe_v10.WIDE_ARM}` recipe and `{arm}` the shipped "
        "policy's DAgger round 1 from it, both unchanged (the code's channels-last layout), "
        "on a seed they had not run on. Round 1 flies the first "
        f"{probe_v19.episodes(s)} scenes of every suite row: `(seen)` pools the first "
        f"{probe_v19.seen(s)}, `(fresh)` the others; the straight line and the shipped "
        "policy (seed 0 of the same recipe, default layout) are probe v19's, on the same "
        "scenes (evaluation is deterministic). Success (Wilson 95% interval). **Bold**: "
        "better than the obstacle-blind line on the same scenes; *(≤ straight)*: not.",
        "",
        *probe_v19.beside(parts, v19),
    ]
    data: dict = {"arms": parts, "ships_at": SHIPS, "moved_at": MOVED}
    means = {k: heldout_mean(p["rows"]) for k, p in parts.items()}
    data["heldout"] = means
    seen = {k.split(" ")[0]: x for k, x in means.items() if k.endswith("(seen)")}
    if seen:
        earlier = [f"{run}: " + ", ".join(f"seed {k} {x:.0%}" for k, x in sorted(m.items()))
                   for run, m in seed_means(docs).items() if m]  # fmt: skip
        here = ", ".join(f"seed {k.rsplit('-s', 1)[1]} {x:.0%}" for k, x in sorted(seen.items()))
        lines.append(
            "Round 1 of the recipe, held-out mean of rows on the seen scenes: "
            + "; ".join([*earlier, f"here (channels-last): {here}"])
            + "."
        )
        lines.append("")
    v10 = read_json(docs / "probe_v10.json").get("wide_by_seed", {})
    before = ", ".join(f"seed {k} {x:.0%}" for k, x in sorted(v10.items()))
    for k, p in probe_v28.split(out, s, BC_ARM).items():
        if k.startswith(f"{BC_ARM}-s") and k.endswith("(seen)"):
            data.setdefault("bc_heldout", {})[k] = heldout_mean(p["rows"])
            lines.append(
                f"BC alone (`{k.split(' ')[0]}`, the seen scenes): held-out "
                f"{heldout_mean(p['rows']):.0%}" + (f" (probe v10's: {before})" if before else "")
                + "."
            )  # fmt: skip
            lines.append("")
    fresh = {k.split(" ")[0]: p["rows"] for k, p in parts.items() if k.endswith("(fresh)")}
    if fresh:
        shipped = v19.get("shipped (fresh)", {}).get("rows")
        ships = [a for a, rows in fresh.items() if heldout_mean(rows) >= SHIPS
                 and rows.get("moved-start", {}).get("success_rate", 0.0) >= MOVED]  # fmt: skip
        data["replaces"] = ships
        lines.append(
            "On the fresh scenes round 1 flies "
            + ", ".join(
                f"{heldout_mean(rows):.0%} held-out and "
                f"{rows.get('moved-start', {}).get('success_rate', 0):.0%} moved-start "
                f"({a})"
                for a, rows in fresh.items()
            )  # fmt: skip
            + (
                f"; the shipped policy {heldout_mean(shipped):.0%} and "
                f"{shipped['moved-start']['success_rate']:.0%}"
                if shipped
                else ""
            )  # fmt: skip
            + f". The rule set before the run asks {SHIPS:.0%} and {MOVED:.0%}: "
            + (
                f"{', '.join(ships)} would replace the shipped policy."
                if ships
                else "it does not replace the shipped policy."
            )  # fmt: skip
        )
    data["minutes"] = compute_spent(out)
    if data["minutes"]:
        lines += ["", minutes_line(data["minutes"], "Wall-clock minutes on 2 cores")]
    return write_probe_docs(docs, "probe_v31", lines, data)


def main() -> None:
    probe_main(__doc__, run_probe, write_probe, ROOT / "out" / "probe-v31", seeds=SEEDS)


if __name__ == "__main__":
    main()
