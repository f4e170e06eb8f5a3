"""Probe v24 (issue 13): does the shipped recipe fly as well on the new frame encoder?
On 2026-12-18 the frame encoder's convolutions lost their biases (the BatchNorm after each
cancels one, and Adam random-walked them on rounding noise) and went channels-last, which
trains the per-sample BC step 1.66x as fast here. The shipped policy loads to the same
actions (its biases folded into BatchNorm), but the recipe now trains another network from
the same seed. Here it runs again with the same flags on the new encoder:

  bc-v24      probe v10's `bc-taut-wide` recipe (6000 steps, cosine rate from 3e-4, the
              100 `columns` + 100 `cylinders` DART flights, velocity-free labels from the
              0.35 m expert), BC seed 0 (the shipped policy's) unless `--seeds` says more
  dagger-v24  round 1 of the shipped policy's DAgger (2 iterations of 30 learner flights on
              `cylinders`, +1 m per iteration, 1000 updates, relabelled at 0.35 m) from it,
              on the scenes probe v11's round 1 flew on that seed

The references are probe v10's BC and probe v11's round 1 on the same seed (the shipped
policy), on the same suite scenes. Decided before the results: the new encoder holds the
recipe if round 1's held-out mean is at least 69%, the shipped policy's 77% less two
standard errors of a 100-flight mean (4 points each). Round 1 is evaluated before the BC.

    python -m experiments.probe_v24   # about 40 min per seed on 2 cores; it resumes
"""

from __future__ import annotations

from pathlib import Path

from experiments import probe_v18
from experiments.probes import probe_main
from experiments.results import write_probe_docs
from experiments.study import ROOT, Scale

BC_ARM = "bc-v24"
DAGGER = "dagger-v24"
SEEDS = (0,)  # the shipped policy's seed
HOLDS = 0.69  # round 1's held-out mean that keeps the recipe (set before the run)


def run_probe(out: Path, s: Scale, workers: int, seeds: tuple[int, ...] = SEEDS) -> None:
    probe_v18.run_recipe(out, s, workers, BC_ARM, DAGGER, seeds)


def write_probe(out: Path, docs: Path, s: Scale) -> Path:
    dagger = probe_v18.dagger_arm(s, DAGGER)
    change = (
        "one change, in the code rather than the flags: the frame encoder's convolutions "
        "have no bias and run channels-last."
    )
    arms, lines, held = probe_v18.recipe_head(
        out, docs, s, "Probe v24: the shipped recipe on the new frame encoder", "probe_v24",
        (BC_ARM, dagger), change, ("the old encoder", "the old encoder"),
    )  # fmt: skip
    means = held.get(dagger, {})
    if means:
        worst = min(means.values())
        verdict = "holds" if worst >= HOLDS else "does not hold"
        lines += ["", f"Round 1's held-out mean is {worst:.0%} on its worst seed against the "
                  f"{HOLDS:.0%} set before the run: the recipe {verdict} on the new "
                  "encoder."]  # fmt: skip
    loss_lines, loss = probe_v18.recipe_losses(out, docs, BC_ARM, "MSE", "the old encoder")
    lines += loss_lines
    tail, minutes, misses = probe_v18.recipe_tail(out, docs, DAGGER, arms, (BC_ARM, dagger))
    lines += tail
    data = {"arms": arms, "losses": {BC_ARM: loss}, "holds_at": HOLDS,
            "heldout_by_seed": {a: x for a, x in held.items() if x},
            "far_end_misses": {a: m.round(3).tolist() for a, m in misses.items()},
            "minutes": minutes}  # fmt: skip
    return write_probe_docs(docs, "probe_v24", lines, data)


def main() -> None:
    probe_main(__doc__, run_probe, write_probe, ROOT / "out" / "probe-v24", seeds=SEEDS)


if __name__ == "__main__":
    main()
