"""Probe v18 (issue 13): does the shipped recipe fly better without the GRU?
In the results study the `nogru` ablation (the 4 frames stacked as channels, no GRU) flew
69% of held-out scenes against the GRU's 64% on three seeds (walls 53% against 42%), and
Agile Autonomy found a reactive student (history 1) best. Since then every probe changed
the data, the labels or the DAgger step, always with the GRU. Here the shipped policy's
recipe runs again with `--no-gru` as its one change:

  bc-nogru      probe v10's `bc-taut-wide` recipe (6000 steps, cosine rate from 3e-4, the
                100 `columns` + 100 `cylinders` DART flights, velocity-free labels from the
                0.35 m expert) with `--no-gru`, BC seeds 0 and 1 as probe v10 ran
  dagger-nogru  round 1 of the shipped policy's DAgger (2 iterations of 30 learner flights
                on `cylinders`, +1 m per iteration, 1000 updates, relabelled at 0.35 m) from
                each seed's `bc-nogru`, on the scenes probe v11's round 1 flew on that seed

The references are probe v10's BC and probe v11's round 1 on the same seeds (seed 0's
round 1 is the shipped policy), on the same suite scenes. Decided before the results:
`--no-gru` counts as better only if its round 1 beats the GRU's round 1 on both seeds.
Each seed's round is evaluated before the next seed trains, and the BCs last, so a short
session still has the deciding arm.

    python -m experiments.probe_v18   # about 65 min on 2 cores; it resumes
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np

from experiments import probe_v10, probe_v12, probe_v13
from experiments.probe_v7 import SEED
from experiments.probe_v10 import wide_steps
from experiments.probes import probe_main
from experiments.results import goal_misses, probe_table, read_json, write_probe_docs
from experiments.study import ROOT, SUITES, Scale, dagger_rounds, evaluate
from experiments.study import pretrain as run_pretrain

BC_ARM = "bc-nogru"
DAGGER = "dagger-nogru"
BC_SEEDS = probe_v10.WIDE_SEEDS  # probe v10 and v11 ran these; BC and its round 1 per seed


def run_probe(out: Path, s: Scale, workers: int) -> None:
    run_recipe(out, s, workers, BC_ARM, DAGGER, BC_SEEDS, "--no-gru")


def run_recipe(
    out: Path,
    s: Scale,
    workers: int,
    bc_arm: str,
    dagger: str,
    seeds: tuple[int, ...],
    *flags: str,
    retrain: tuple[str, ...] = (),
) -> None:
    """The shipped recipe on probe v10's wide demos with BC's extra `flags` (and DAgger's
    retraining's, `retrain`): each seed's BC and its DAgger round 1, the round evaluated
    before the next seed trains, the BCs last."""
    w = ["--workers", str(workers)]
    demos = probe_v13.wide_demos(out, s, w)
    evaluate(out, "straight", SEED, "straight", SUITES, s, workers)
    recipe = replace(s, bc_steps=wide_steps(s), bc_schedule="cosine")
    c = probe_v12.chain_scale(s, (probe_v13.round_one(s),))
    bcs = {}
    for seed in seeds:
        bcs[seed] = run_pretrain(out, out / f"{bc_arm}-s{seed}", demos, recipe, seed, *flags)
        run = dagger_rounds(out, bcs[seed], demos, c, seed, w, name=dagger, extra=retrain)
        evaluate(out, dagger_arm(s, dagger), seed, str(run), SUITES, s, workers)
    for seed, bc in bcs.items():
        evaluate(out, bc_arm, seed, str(bc), SUITES, s, workers)


def dagger_arm(s: Scale, dagger: str = DAGGER) -> str:
    return f"{dagger}-it{s.rounds[0].iterations}"


def write_probe(out: Path, docs: Path, s: Scale) -> Path:
    change = "`--no-gru`: the 4 frames enter the CNN as channels and no GRU follows."
    arms, lines, held = recipe_head(
        out, docs, s, "Probe v18: the shipped recipe without the GRU", "probe_v18",
        (BC_ARM, dagger_arm(s)), change, ("the GRU recipe", "the same recipe with the GRU"),
    )  # fmt: skip
    loss_lines, loss = recipe_losses(out, docs, BC_ARM, "MSE", "with the GRU")
    lines += loss_lines
    tail, minutes, misses = recipe_tail(out, docs, DAGGER, arms, (BC_ARM, dagger_arm(s)))
    lines += tail
    data = recipe_data(arms, BC_ARM, loss, held, misses, minutes)
    return write_probe_docs(docs, "probe_v18", lines, data)


def recipe_head(
    out: Path,
    docs: Path,
    s: Scale,
    title: str,
    module: str,
    arms: tuple[str, str],
    change: str,
    reference: tuple[str, str],
) -> tuple[dict, list[str], dict]:
    """The opening of a probe that runs the shipped recipe (BC, then DAgger round 1) with
    one `change`: what ran, its table beside probe v12's shipped policy, and the held-out
    mean seed by seed beside the recipe without the change (`reference`: its name beside
    the shipped policy, and in the seed lines' brackets). Returns (arms, lines, held)."""
    bc, dagger = arms
    found, table = probe_table(out, ("straight", bc, dagger))
    lines = [
        f"# {title}",
        "",
        f"Written by `python -m experiments.{module}` from a real run on a 2-core CPU.",
        "",
        f"`{bc}` is probe v10's `{probe_v10.WIDE_ARM}` recipe ({wide_steps(s)} steps of "
        f"64, cosine rate from {s.bc_lr}; velocity-free labels from the {probe_v10.WIDE} m "
        f"expert on its 100 `columns` + 100 `cylinders` DART flights) with {change} "
        f"`{dagger}` is the shipped policy's DAgger round 1 (the seeds and scenes of "
        f"probe v11's round 1 on each seed) from each seed's `{bc}`. "
        f"Success, {s.eval_episodes} episodes per row and seed (Wilson 95% interval); "
        f"both arms pool the seeds that ran (of {', '.join(map(str, BC_SEEDS))}). "
        "**Bold**: better than the obstacle-blind line on that row; *(≤ straight)*: not.",
        "",
        *table,
        *probe_v10.reference(
            read_json(docs / "probe_v12.json"),
            found["straight"]["rows"],
            "shipped",
            f"{reference[0]}, seed 0: probe v10's BC, then this DAgger round; probe v12's "
            "evaluation",
            source="v12",
        ),
    ]
    seed_lines, held = probe_v13.by_seed_lines(
        out, docs, bc, dagger, reference[1], "probe v11's round 1 from it"
    )
    return found, lines + seed_lines, held


def recipe_losses(
    out: Path, docs: Path, bc: str, what: str, reference: str
) -> tuple[list[str], dict]:
    """The demo validation loss lines of `bc` per seed (`what` it measures), after probe
    v10's BC (`reference`: how it differs)."""
    loss_lines, loss = probe_v13.seed_loss_lines(out, bc, BC_SEEDS)
    lines = ["", f"Demo validation loss ({what} to the expert's label on held-back demo "
             "episodes; BC keeps the best weights):", ""]  # fmt: skip
    old = read_json(docs / "probe_v10.json").get("losses", {}).get(probe_v10.WIDE_ARM)
    if old:
        lines.append(f"- {probe_v10.WIDE_ARM}, {reference} (seed 0): last {old['val_loss']:.4f} "
                     f"at step {old['step']} (training loss {old['train_loss']:.4f})")  # fmt: skip
    return lines + loss_lines, loss


def recipe_data(
    arms: dict, bc: str, loss: dict, held: dict, misses: dict, minutes: float, **extra
) -> dict:
    """The results file of a one-change recipe probe; `extra` holds the probe's own keys."""
    return {"arms": arms, "losses": {bc: loss},
            "heldout_by_seed": {a: x for a, x in held.items() if x}, **extra,
            "far_end_misses": {a: m.round(3).tolist() for a, m in misses.items()},
            "minutes": minutes}  # fmt: skip


def recipe_tail(
    out: Path, docs: Path, dagger: str, arms: dict, pair: tuple[str, str]
) -> tuple[list[str], float, dict[str, np.ndarray]]:
    """The closing lines of a one-change recipe probe: the round's learner flights and the
    exits (`probe_v13.chain_lines`), then where the `pair` (BC arm, DAgger arm)'s far-end
    exits missed the goal, before the compute line. Returns (lines, minutes, misses)."""
    tail, minutes = probe_v13.chain_lines(out, docs, dagger, arms, BC_SEEDS)
    misses = {a: goal_misses(out, a) for a in pair}
    return tail[:-2] + miss_lines(misses) + tail[-2:], minutes, misses


def miss_lines(misses: dict[str, np.ndarray]) -> list[str]:
    """Where the far-end exits missed the goal: how far from its centre, and to which side."""
    lines = [f"- {a}: {len(m)} passed the goal a median {np.median(np.hypot(*m.T)):.2f} m from "
             f"its centre at their closest (the goal's radius: 1 m), {int((m[:, 0] > 0).sum())} "
             f"of them to its +y side, {int((m[:, 0] < 0).sum())} to its -y side"
             for a, m in misses.items() if len(m)]  # fmt: skip
    return (
        ["", "The flights that left through the far end flew past the goal:", "", *lines]
        if lines
        else []
    )


def main() -> None:
    probe_main(__doc__, run_probe, write_probe, ROOT / "out" / "probe-v18")


if __name__ == "__main__":
    main()
