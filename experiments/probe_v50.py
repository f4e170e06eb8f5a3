"""Probe v50 (issue 13): an L1 imitation loss on today's recipe. `experiments.contacts` says
most crashes are into an obstacle the camera saw, walls head-on. Where one view's labels
go round it both ways, MSE fits their mean, which flies into it; L1 (`--loss l1`, the loss
ACT trains its actions with) fits their median per axis, the side most labels take. On
each seed:

  bc-l1  probe v44's `bc-bf16-sK` BC (the same weights as the control's), trained on for
         `bc-more`'s 8000 steps of 64 (cosine from 2e-4, the last step's weights, bf16)
         with `--loss l1` on study v6's 800 flights

against probe v44's `bc-bf16`: the same 8000 steps from the same BC under MSE. Both fly the
first 60 scenes of every suite row: `(seen)` pools the first 20, `(fresh)` the other 40.

Decided before the run, on the fresh scenes: the L1 loss is worth adopting if `bc-l1` beats
`bc-bf16` on the held-out mean of rows on at least two of the three seeds and by at least
3 points pooled. No held-out shape is trained on.

    python -m experiments.probe_v50   # about 20 min per seed once probe v44 has run
"""

from __future__ import annotations

from pathlib import Path

from experiments import probe_v44, probe_v45, probe_v46
from experiments.probe_v37 import LR, STEPS
from experiments.probes import probe_main
from experiments.study import ROOT, Scale

ARM, BASE = "bc-l1", probe_v44.ARM
SEEDS = probe_v45.SEEDS
V44_OUT = probe_v45.V44_OUT


def run_probe(out: Path, s: Scale, workers: int, seeds: tuple[int, ...] = SEEDS) -> None:
    sk = lambda seed: V44_OUT / f"{BASE}-sK-s{seed}"  # noqa: E731 (the control's own BC)
    probe_v46.train_on_beside_v44(out, s, workers, seeds, ARM, sk, "--loss", "l1",
                                  base_out=V44_OUT)  # fmt: skip


def write_probe(out: Path, docs: Path, s: Scale, base_out: Path = V44_OUT) -> Path:
    losses = probe_v46.flown_losses(((ARM, out), (BASE, base_out)))
    head = [
        "# Probe v50: an L1 imitation loss on today's recipe",
        "",
        "Written by `python -m experiments.probe_v50` from a real run on a 2-core CPU.",
        "",
        f"`{ARM}` is probe v44's `{BASE}-sK` BC on each seed (the control's own weights), "
        f"trained on for {STEPS} steps of 64 (cosine from {LR:g}, the last step's weights, "
        "bf16) with `--loss l1` (each action axis fits the labels' median, not their mean) "
        f"on study v6's 800 flights; `{BASE}` is the same steps under MSE. The last logged "
        f"loss of each run (training, the L1 for `{ARM}`; validation, the MSE for both): "
        f"{probe_v46.loss_text(losses)}.",
    ]
    return probe_v45.write_beside(out, docs, s, ARM, "probe_v50", head, "the L1 loss",
                                  "l1", base_out, {"last_loss": losses})  # fmt: skip


def main() -> None:
    probe_main(__doc__, run_probe, write_probe, ROOT / "out" / "probe-v50", SEEDS, scale="v6")


if __name__ == "__main__":
    main()
