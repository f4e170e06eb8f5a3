"""Probe v26 (issue 13): does mirroring the samples left-right lift the shipped recipe?
The families draw a scene and its reflection through y = 0 alike, and the camera sees the
reflected world exactly flipped (tests/sim/test_env.py). So a sample with its frames
flipped left-right and the y parts of its state and label negated is another true sample,
from a scene the demos never flew. BC and DAgger's retraining with `--mirror` reflect each
window with probability 1/2, which doubles the scenes behind the data at no extra cost per
update:

  bc-mirror      probe v10's `bc-taut-wide` recipe (6000 steps, cosine rate from 3e-4, the
                 100 `columns` + 100 `cylinders` DART flights, velocity-free labels from the
                 0.35 m expert) with `--mirror`, trained channels-last as shipped since probe
                 v25, BC seed 0 (the shipped policy's) unless `--seeds` says more
  dagger-mirror  round 1 of the shipped policy's DAgger (2 iterations of 30 learner flights
                 on `cylinders`, +1 m per iteration, 1000 updates, relabelled at 0.35 m)
                 from it, retraining with `--mirror`, on the scenes probe v11's round 1
                 flew on that seed

The references are probe v25 (the same recipe unmirrored, the same layout: round 1 74% and
73% held-out on seeds 0 and 1), and probe v10's BC and v11's round 1 (the default layout),
on the same suite scenes. Decided before the results: mirroring counts as a lift only if
round 1's held-out mean on seed 0 is at least 82%, probe v25's 74% plus two standard errors
of a 100-flight mean (4 points each), and no seed that ran falls below probe v25's 69% bar.

    python -m experiments.probe_v26   # about 35 min per seed on 2 cores; it resumes
"""

from __future__ import annotations

from pathlib import Path

from experiments import probe_v18
from experiments.probes import probe_main
from experiments.results import read_json, write_probe_docs
from experiments.study import ROOT, Scale

BC_ARM = "bc-mirror"
DAGGER = "dagger-mirror"
SEEDS = (0,)  # the shipped policy's seed
LIFTS = 0.82  # round 1's held-out mean on seed 0 that counts as a lift (set before the run)
FLOOR = 0.69  # probe v25's bar: no seed below it
MIRROR = ("--mirror",)


def run_probe(out: Path, s: Scale, workers: int, seeds: tuple[int, ...] = SEEDS) -> None:
    probe_v18.run_recipe(out, s, workers, BC_ARM, DAGGER, seeds, *MIRROR, retrain=MIRROR)


def verdict(means: dict) -> str:
    """Whether round 1's held-out means by seed (int or str keys) meet the rule set before
    the run."""
    means = {str(k): v for k, v in means.items()}
    if "0" not in means:
        return "undecided: seed 0 has not run"
    if means["0"] >= LIFTS and min(means.values()) >= FLOOR:
        return "a lift"
    if min(means.values()) < FLOOR:
        return "a loss"
    return "no detectable change"


def write_probe(out: Path, docs: Path, s: Scale) -> Path:
    dagger = probe_v18.dagger_arm(s, DAGGER)
    change = (
        "`--mirror`: each window of 4 consecutive samples is reflected with probability "
        "1/2 (frames flipped left-right, the y parts of state and label negated), in BC and "
        "in DAgger's retraining."
    )
    arms, lines, held = probe_v18.recipe_head(
        out, docs, s, "Probe v26: the shipped recipe on mirrored samples", "probe_v26",
        (BC_ARM, dagger), change, ("unmirrored", "unmirrored, the default layout"),
    )  # fmt: skip
    v25 = read_json(docs / "probe_v25.json").get("heldout_by_seed", {})
    ref = {"BC": v25.get("bc-v25", {}), "round 1": v25.get("dagger-v25-it2", {})}
    lines += ["", "Probe v25, the same recipe unmirrored and channels-last: "
              + "; ".join(f"{k} {', '.join(f'seed {s_} {v:.0%}' for s_, v in r.items())}"
                          for k, r in ref.items() if r) + "."]  # fmt: skip
    means = {str(k): v for k, v in held.get(dagger, {}).items()}
    if means:
        lines += ["", f"Round 1's held-out mean is {means.get('0', float('nan')):.0%} on seed 0 "
                  f"(a lift needs {LIFTS:.0%}) and {min(means.values()):.0%} on its worst seed "
                  f"(floor {FLOOR:.0%}), both set before the run: {verdict(means)}."]  # fmt: skip
    loss_lines, loss = probe_v18.recipe_losses(out, docs, BC_ARM, "MSE", "unmirrored")
    lines += loss_lines
    tail, minutes, misses = probe_v18.recipe_tail(out, docs, DAGGER, arms, (BC_ARM, dagger))
    lines += tail
    data = probe_v18.recipe_data(
        arms, BC_ARM, loss, held, misses, minutes, lifts_at=LIFTS, floor=FLOOR,
        verdict=verdict(means),
    )  # fmt: skip
    return write_probe_docs(docs, "probe_v26", lines, data)


def main() -> None:
    probe_main(__doc__, run_probe, write_probe, ROOT / "out" / "probe-v26", seeds=SEEDS)


if __name__ == "__main__":
    main()
