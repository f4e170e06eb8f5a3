"""Probe v48 (issue 13): a wider frame encoder. Every policy so far has the CNN of the
paper's Fig. 4 at widths 16-32-32-64 (the last conv map 64 x 5 x 8 into a 256 feature). The
training loss ends near a third of the validation loss, and neither more flights (probe
v37), more steps (probe v46), an ensemble (probe v41) nor other frames (probes v43, v47) moved
the fresh held-out mean off about 85%. Capacity is the lever not tried. On each seed:

  bc-wide-cnn  probe v44's `bc-bf16` recipe (study v6's BC, then 8000 steps of 64, cosine
               from 2e-4, the last step's weights, bf16) with `--channels 16,32,64,128`:
               the last two conv layers twice as wide (2x the final map's channels), on
               study v6's 800 flights

against probe v44's `bc-bf16`, the same recipe and flights at today's widths. The widths were
picked for cost, before the run: 16,32,64,128 trains 1.46x slower than today's on this CPU
(32,64,64,128: 2.05x; 300-step bf16 runs side by side). Both fly the first 60 scenes of every
suite row: `(seen)` pools the first 20, `(fresh)` the other 40.

Decided before the run, on the fresh scenes: the wider encoder is worth adopting if
`bc-wide-cnn` beats `bc-bf16` on the held-out mean of rows on at least two of the three seeds
and by at least 3 points pooled. No held-out shape is trained on.

    python -m experiments.probe_v48   # about 45 min per seed past probe v44's runs
"""

from __future__ import annotations

from pathlib import Path

from experiments import probe_v44, probe_v45, probe_v46
from experiments.probe_v37 import LR, STEPS
from experiments.probes import probe_main
from experiments.study import ROOT, Scale, collect_demos, demo_parts

ARM, BASE = "bc-wide-cnn", probe_v44.ARM
CHANNELS = (16, 32, 64, 128)
SEEDS = probe_v45.SEEDS
V44_OUT = probe_v45.V44_OUT


def run_probe(out: Path, s: Scale, workers: int, seeds: tuple[int, ...] = SEEDS) -> None:
    demos = collect_demos(
        probe_v44.STUDY_OUT, "demos", demo_parts(s), s, ["--workers", str(workers)]
    )
    net = ("--channels", ",".join(map(str, CHANNELS)))
    for seed in seeds:  # seed by seed, each beside its control, so a stopped probe has pairs
        probe_v44.run_seed(V44_OUT, s, workers, demos, seed)  # the control; done if it ran
        probe_v44.run_seed(out, s, workers, demos, seed, ARM, net)


def write_probe(out: Path, docs: Path, s: Scale, base_out: Path = V44_OUT) -> Path:
    losses = probe_v46.flown_losses(((ARM, out), (BASE, base_out)))
    widths = "-".join(map(str, CHANNELS))
    head = [
        "# Probe v48: a wider frame encoder",
        "",
        "Written by `python -m experiments.probe_v48` from a real run on a 2-core CPU.",
        "",
        f"`{ARM}` is probe v44's `{BASE}` recipe (study v6's BC, then {STEPS} steps of 64, "
        f"cosine from {LR:g}, the last step's weights, bf16) on each seed, with the frame "
        f"CNN's conv widths {widths} (`--channels`) where `{BASE}` has 16-32-32-64, on study "
        "v6's 800 flights. The last logged loss of each run (training, validation): "
        f"{probe_v46.loss_text(losses)}.",
    ]
    data = {"channels": list(CHANNELS), "last_loss": losses}
    return probe_v45.write_beside(out, docs, s, ARM, "probe_v48", head, "the wider encoder",
                                  "wide_cnn", base_out, data)  # fmt: skip


def main() -> None:
    probe_main(__doc__, run_probe, write_probe, ROOT / "out" / "probe-v48", SEEDS, scale="v6")


if __name__ == "__main__":
    main()
