"""Probe v25 (issue 13): does the shipped recipe fly as well when BC trains channels-last?
Probe v24 changed two things at once (no conv biases, channels-last weights) and missed its
bar. Here the network is unchanged and only training's memory layout differs: `pretrain`
(so DAgger's retraining too) keeps the convolutions' weights channels-last, which oneDNN
trains 1.3-1.7x faster on these CPUs. The values are those of the default layout to within
rounding, but the rounding differs, so from the same seed the run drifts to another network,
as from another seed:

  bc-v25      probe v10's `bc-taut-wide` recipe (6000 steps, cosine rate from 3e-4, the
              100 `columns` + 100 `cylinders` DART flights, velocity-free labels from the
              0.35 m expert), BC seed 0 (the shipped policy's) unless `--seeds` says more
  dagger-v25  round 1 of the shipped policy's DAgger (2 iterations of 30 learner flights on
              `cylinders`, +1 m per iteration, 1000 updates, relabelled at 0.35 m) from it,
              on the scenes probe v11's round 1 flew on that seed

The references are probe v10's BC and probe v11's round 1 on the same seed (the shipped
policy), on the same suite scenes. Decided before the results, as for probe v24: the
layout keeps the recipe if round 1's held-out mean is at least 69%, the shipped policy's
77% less two standard errors of a 100-flight mean (4 points each). Round 1 is evaluated
before the BC.

    python -m experiments.probe_v25   # about 35 min per seed on 2 cores; it resumes
"""

from __future__ import annotations

from pathlib import Path

from experiments import probe_v18
from experiments.probes import probe_main
from experiments.results import write_probe_docs
from experiments.study import ROOT, Scale

BC_ARM = "bc-v25"
DAGGER = "dagger-v25"
SEEDS = (0,)  # the shipped policy's seed
HOLDS = 0.69  # round 1's held-out mean that keeps the recipe (set before the run)


def run_probe(out: Path, s: Scale, workers: int, seeds: tuple[int, ...] = SEEDS) -> None:
    probe_v18.run_recipe(out, s, workers, BC_ARM, DAGGER, seeds)


def write_probe(out: Path, docs: Path, s: Scale) -> Path:
    dagger = probe_v18.dagger_arm(s, DAGGER)
    change = (
        "one change, in the code rather than the flags: BC and DAgger's retraining keep "
        "the convolutions' weights channels-last."
    )
    arms, lines, held = probe_v18.recipe_head(
        out, docs, s, "Probe v25: the shipped recipe trained channels-last", "probe_v25",
        (BC_ARM, dagger), change, ("the default layout", "the default layout"),
    )  # fmt: skip
    means = held.get(dagger, {})
    if means:
        worst = min(means.values())
        verdict = "holds" if worst >= HOLDS else "does not hold"
        lines += ["", f"Round 1's held-out mean is {worst:.0%} on its worst seed against the "
                  f"{HOLDS:.0%} set before the run: the recipe {verdict} "
                  "channels-last."]  # fmt: skip
    loss_lines, loss = probe_v18.recipe_losses(out, docs, BC_ARM, "MSE", "the default layout")
    lines += loss_lines
    tail, minutes, misses = probe_v18.recipe_tail(out, docs, DAGGER, arms, (BC_ARM, dagger))
    lines += tail
    data = probe_v18.recipe_data(arms, BC_ARM, loss, held, misses, minutes, holds_at=HOLDS)
    return write_probe_docs(docs, "probe_v25", lines, data)


def main() -> None:
    probe_main(__doc__, run_probe, write_probe, ROOT / "out" / "probe-v25", seeds=SEEDS)


if __name__ == "__main__":
    main()
