"""Probe v23 (issue 13): do labels that turn earlier stop the under-steer?
Probes v20 and v21 found the shipped policy turning to the expert's side too little and too
late: over the last second before its crashes it commanded a median 0.16 sideways (units
of top speed) where its labels said 0.52, and weighing those labels up (v21) or scaling its
commands at test time (v22) made it worse. The labels themselves start to turn late: the
0.35 m expert aims along a plan that hugs each obstacle at 0.35 m beyond the drone's
radius, so most of its sideways command comes in the last metres, where a policy that
lags by a frame has no room left. Probe v10 found that widening the margin from 0.2 m to
0.35 m lifted BC from 60% to 66% held-out. Here the shipped recipe runs again with the
expert's margin at 0.5 m as its one change, in the demos (the same 200 scenes and DART
seeds, flown again) and in DAgger's relabels:

  bc-m50      probe v10's `bc-taut-wide` recipe (6000 steps, cosine rate from 3e-4, 100
              `columns` + 100 `cylinders` DART flights at noise 0.15, velocity-free labels)
              on the 0.5 m expert's demos, BC seeds 0 and 1 as probe v10 ran
  dagger-m50  round 1 of the shipped policy's DAgger (2 iterations of 30 learner flights on
              `cylinders`, +1 m per iteration, 1000 updates) from each seed's `bc-m50`,
              relabelled at 0.5 m, on the scenes probe v11's round 1 flew on that seed

The references are probe v10's BC and probe v11's round 1 on the same seeds (seed 0's
round 1 is the shipped policy), on the same suite scenes. Each round 1 flies the train row
once more with its own expert labelling every visited state, to see whether its crashes
still under-steer. Decided before the results (and 0.5 m, the next step after probe v10's
0.2 -> 0.35 m): the margin counts as better only if its round 1 beats the 0.35 m round 1 on
every seed that ran. Each seed is evaluated before the next trains.

    python -m experiments.probe_v23   # about 50 min per seed on 2 cores; it resumes
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

from experiments import probe_v10, probe_v12, probe_v13, probe_v18
from experiments.probe_v7 import SEED
from experiments.probe_v10 import wide_steps
from experiments.probe_v20 import LABELLED, labelled_crashes
from experiments.probes import probe_main
from experiments.results import write_probe_docs
from experiments.study import ROOT, SUITES, Scale, collect_demos, dagger_rounds, evaluate
from experiments.study import pretrain as run_pretrain

MARGIN = 0.5  # m beyond the drone's radius: the demos' and the relabels' expert
BC_ARM = "bc-m50"
DAGGER = "dagger-m50"
BC_SEEDS = probe_v10.WIDE_SEEDS


def labels(s: Scale) -> Scale:
    """`s` with this probe's expert: velocity-free, at MARGIN."""
    return replace(s, expert_margin=MARGIN, velocity_gain=0.0)


def run_probe(out: Path, s: Scale, workers: int, seeds: tuple[int, ...] = BC_SEEDS) -> None:
    w = ["--workers", str(workers)]
    parts = tuple((family, 0) for family in probe_v10.FAMILIES)
    demos = collect_demos(out, "demos-m50", parts, labels(s), w, prefix="demos-m50")
    evaluate(out, "straight", SEED, "straight", SUITES, s, workers)
    recipe = replace(s, bc_steps=wide_steps(s), bc_schedule="cosine")
    c = replace(probe_v12.chain_scale(s, (probe_v13.round_one(s),)), expert_margin=MARGIN)
    for seed in seeds:
        bc = run_pretrain(out, out / f"{BC_ARM}-s{seed}", demos, recipe, seed)
        run = dagger_rounds(out, bc, demos, c, seed, w, name=DAGGER)
        evaluate(out, dagger_arm(s), seed, str(run), SUITES, s, workers)
        evaluate(out, BC_ARM, seed, str(bc), SUITES, s, workers)
        # the train row again, the same flights, with the 0.5 m expert labelling them
        where = f"{dagger_arm(s)}{LABELLED}"
        evaluate(out, where, seed, str(run), ("train",), labels(s), workers, True)


def dagger_arm(s: Scale) -> str:
    return f"{DAGGER}-it{s.rounds[0].iterations}"


def write_probe(out: Path, docs: Path, s: Scale) -> Path:
    change = (
        f"one change: the expert's margin is {MARGIN:g} m instead, in the demos (the same "
        "scenes and DART seeds, flown again) and in DAgger's relabels."
    )
    arms, lines, held = probe_v18.recipe_head(
        out, docs, s, f"Probe v23: the shipped recipe on labels from the {MARGIN:g} m expert",
        "probe_v23", (BC_ARM, dagger_arm(s)), change, ("0.35 m", "the 0.35 m recipe"),
    )  # fmt: skip
    crash_text, crash_data = labelled_crashes(
        out, (dagger_arm(s),), f"against the {MARGIN:g} m expert's labels; probe v20's "
        "shipped policy: 0.044 against the 0.35 m expert's",
    )  # fmt: skip
    lines += crash_text
    loss_lines, loss = probe_v18.recipe_losses(
        out, docs, BC_ARM, f"MSE (to the {MARGIN:g} m expert's labels here)", "0.35 m labels"
    )
    lines += loss_lines
    tail, minutes, misses = probe_v18.recipe_tail(out, docs, DAGGER, arms, (BC_ARM, dagger_arm(s)))
    lines += tail
    data = probe_v18.recipe_data(
        arms, BC_ARM, loss, held, misses, minutes, expert_margin=MARGIN, **crash_data
    )
    return write_probe_docs(docs, "probe_v23", lines, data)


def main() -> None:
    probe_main(__doc__, run_probe, write_probe, ROOT / "out" / "probe-v23", seeds=BC_SEEDS)


if __name__ == "__main__":
    main()
