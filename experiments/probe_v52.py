"""Probe v52 (issue 13): the L1 loss in both training cycles. Probe v50 trained the second
cycle alone under `--loss l1`, from BC weights fitted under MSE. Here the first cycle fits
the labels' median too. On each seed:

  bc-l1-both  probe v44's `bc-bf16` recipe (study v6's BC from scratch, early-stopped on
              the validation MSE, then 8000 steps of 64, cosine from 2e-4, the last step's
              weights, bf16) with `--loss l1` in both cycles, on study v6's 800 flights

against probe v44's `bc-bf16`, the same recipe and flights under MSE. Both fly the first 60
scenes of every suite row: `(seen)` pools the first 20, `(fresh)` the other 40.

Decided before the run, on the fresh scenes: L1 in both cycles is worth adopting if
`bc-l1-both` beats `bc-bf16` on the held-out mean of rows on at least two of the three seeds
and by at least 3 points pooled. No held-out shape is trained on.

    python -m experiments.probe_v52   # about 35 min per seed past probe v44's runs
"""

from __future__ import annotations

from pathlib import Path

from experiments import probe_v44, probe_v45, probe_v46
from experiments.probe_v37 import LR, STEPS
from experiments.probes import probe_main
from experiments.study import ROOT, Scale, collect_demos, demo_parts

ARM, BASE = "bc-l1-both", probe_v44.ARM
SEEDS = probe_v45.SEEDS
V44_OUT = probe_v45.V44_OUT
L1 = ("--loss", "l1")


def run_probe(out: Path, s: Scale, workers: int, seeds: tuple[int, ...] = SEEDS) -> None:
    demos = collect_demos(
        probe_v44.STUDY_OUT, "demos", demo_parts(s), s, ["--workers", str(workers)]
    )
    for seed in seeds:  # seed by seed, each beside its control, so a stopped probe has pairs
        probe_v44.run_seed(V44_OUT, s, workers, demos, seed)  # the control; done if it ran
        probe_v44.run_seed(out, s, workers, demos, seed, ARM, train=L1)


def write_probe(out: Path, docs: Path, s: Scale, base_out: Path = V44_OUT) -> Path:
    losses = probe_v46.flown_losses(((ARM, out), (BASE, base_out)))
    head = [
        "# Probe v52: the L1 loss in both training cycles",
        "",
        "Written by `python -m experiments.probe_v52` from a real run on a 2-core CPU.",
        "",
        f"`{ARM}` is probe v44's `{BASE}` recipe (study v6's BC from scratch, early-stopped "
        f"on the validation MSE, then {STEPS} steps of 64, cosine from {LR:g}, the last step's "
        "weights, bf16) on each seed with `--loss l1` in both cycles (each action axis fits "
        f"the labels' median), on study v6's 800 flights; `{BASE}` is the same under MSE. "
        f"The last logged loss of each run (training, the L1 for `{ARM}`; validation, the MSE "
        f"for both): {probe_v46.loss_text(losses)}.",
    ]
    return probe_v45.write_beside(out, docs, s, ARM, "probe_v52", head, "L1 in both cycles",
                                  "l1_both", base_out, {"last_loss": losses})  # fmt: skip


def main() -> None:
    probe_main(__doc__, run_probe, write_probe, ROOT / "out" / "probe-v52", SEEDS, scale="v6")


if __name__ == "__main__":
    main()
