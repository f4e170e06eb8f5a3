"""Probe v21 (issue 13): does weighing the steering labels stop the under-steer?
Probe v20 labelled every state the shipped policy visits with the training labels' expert.
Over the last second before its crashes it commanded a median 0.16 sideways (units of top
speed) on the train row where the labels said 0.52, and the same held on every held-out
row but walls: it turns to the expert's side, too little and too late. In the demos the
label's part across the goal's direction has a median of 0.06 and a 95th percentile of
0.32, so the cruise at the goal dominates an unweighted MSE and the few steering states
are fitted least. Here the shipped recipe runs again with `--dodge-weight 8` as its one
change, in BC and in DAgger's retraining: each sample weighs 1 + 8 x its label's part
across the goal's direction, scaled to mean 1 per batch. On the demos that lifts the
states steering more than 0.15 (21% of them) from 21% of the loss's weight to 37%.

  bc-dodge      probe v10's `bc-taut-wide` recipe (6000 steps, cosine rate from 3e-4, the
                100 `columns` + 100 `cylinders` DART flights, velocity-free labels from the
                0.35 m expert) with the weights, BC seeds 0 and 1 as probe v10 ran
  dagger-dodge  round 1 of the shipped policy's DAgger (2 iterations of 30 learner flights
                on `cylinders`, +1 m per iteration, 1000 updates, relabelled at 0.35 m) from
                each seed's `bc-dodge`, retraining with the weights, on the scenes probe
                v11's round 1 flew on that seed

The references are probe v10's BC and probe v11's round 1 on the same seeds (seed 0's
round 1 is the shipped policy), on the same suite scenes. The shipped policy and each
trained arm fly the train row once more with the expert labelling every visited state, to
see whether the crashes still under-steer. Decided before the results (and k = 8, from the
demos' label spread alone): the weights count as better only if their round 1 beats the
unweighted round 1 on every seed that ran. Each seed is evaluated before the next trains.

    python -m experiments.probe_v21   # about 50 min per seed on 2 cores; it resumes
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

from experiments import probe_v10, probe_v12, probe_v13, probe_v18
from experiments.probe_v7 import SEED
from experiments.probe_v10 import wide_steps
from experiments.probe_v20 import LABELLED, label_scale, labelled_crashes
from experiments.probes import probe_main
from experiments.results import write_probe_docs
from experiments.study import ROOT, SHIPPED, SUITES, Scale, dagger_rounds, evaluate
from experiments.study import pretrain as run_pretrain

DODGE = 8.0
BC_ARM = "bc-dodge"
DAGGER = "dagger-dodge"
BC_SEEDS = probe_v10.WIDE_SEEDS


def run_probe(out: Path, s: Scale, workers: int, seeds: tuple[int, ...] = BC_SEEDS) -> None:
    w = ["--workers", str(workers)]
    weights = ("--dodge-weight", str(DODGE))
    demos = probe_v13.wide_demos(out, s, w)
    evaluate(out, "straight", SEED, "straight", SUITES, s, workers)
    labelled(out, "shipped", SEED, SHIPPED, s, workers)
    recipe = replace(s, bc_steps=wide_steps(s), bc_schedule="cosine")
    c = probe_v12.chain_scale(s, (probe_v13.round_one(s),))
    for seed in seeds:
        bc = run_pretrain(out, out / f"{BC_ARM}-s{seed}", demos, recipe, seed, *weights)
        run = dagger_rounds(out, bc, demos, c, seed, w, name=DAGGER, extra=weights)
        evaluate(out, dagger_arm(s), seed, str(run), SUITES, s, workers)
        evaluate(out, BC_ARM, seed, str(bc), SUITES, s, workers)
        for arm, policy in ((BC_ARM, bc), (dagger_arm(s), run)):
            labelled(out, arm, seed, policy, s, workers)


def labelled(out: Path, arm: str, seed: int, policy: Path, s: Scale, workers: int) -> None:
    """The train row again with the training labels' expert labelling every visited state
    (the same flights), as ARM-labelled."""
    evaluate(out, f"{arm}{LABELLED}", seed, str(policy), ("train",), label_scale(s), workers, True)


def dagger_arm(s: Scale) -> str:
    return f"{DAGGER}-it{s.rounds[0].iterations}"


def write_probe(out: Path, docs: Path, s: Scale) -> Path:
    change = (
        f"`--dodge-weight {DODGE:g}`: each sample's loss weighs 1 + {DODGE:g} x its label's "
        "part across the direction to the goal, scaled to mean 1 per batch, in BC and in "
        "DAgger's retraining."
    )
    arms, lines, held = probe_v18.recipe_head(
        out, docs, s, "Probe v21: the shipped recipe with the steering labels weighed up",
        "probe_v21", (BC_ARM, dagger_arm(s)), change, ("unweighted", "the unweighted recipe"),
    )  # fmt: skip
    crash_text, crash_data = labelled_crashes(out, ("shipped", BC_ARM, dagger_arm(s)), "unweighted")
    lines += crash_text
    loss_lines, loss = probe_v18.recipe_losses(
        out, docs, BC_ARM, "unweighted MSE of the action", "unweighted"
    )
    lines += loss_lines
    lines.append("- the training loss is the weighted MSE, so it is not comparable")
    tail, minutes, misses = probe_v18.recipe_tail(out, docs, DAGGER, arms, (BC_ARM, dagger_arm(s)))
    lines += tail
    data = probe_v18.recipe_data(
        arms, BC_ARM, loss, held, misses, minutes, dodge_weight=DODGE, **crash_data
    )
    return write_probe_docs(docs, "probe_v21", lines, data)


def main() -> None:
    probe_main(__doc__, run_probe, write_probe, ROOT / "out" / "probe-v21", seeds=BC_SEEDS)


if __name__ == "__main__":
    main()
