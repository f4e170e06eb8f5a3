"""Probe v47 (issue 13): depth on today's recipe. The issue asks whether depth is what closes
the gap. Study v6 answered on one seed of its DAgger arm, 20 scenes per row: `depth` 85%
held-out against `dagger`'s 77% on that seed, walls lower (55% against 80%). Since then the
recipe has changed to BC trained on for a second cycle (`bc-more`, probe v38), in bf16
(probe v44), and the probes read 40 fresh scenes per row. So, on each seed:

  bc-depth  probe v44's `bc-bf16` recipe (study v6's BC, then 8000 steps of 64, cosine
            from 2e-4, the last step's weights, bf16) on study v6's 800 flights flown again
            with `--image depth`: the same scenes, expert and DART noise, the frames inverse
            depth (uint8 127.5 / z) instead of gray

against probe v44's `bc-bf16` (gray). Both fly the first 60 scenes of every suite row:
`(seen)` pools the first 20, `(fresh)` the other 40, each in the image it was trained on.

Decided before the run, on the fresh scenes: depth closes more of the gap than gray if
`bc-depth` beats `bc-bf16` on the held-out mean of rows on at least two of the three seeds
and by at least 3 points pooled. Gray stays the toolkit's default and the shipped policy's
image whatever this finds (the paper's camera); the answer is for users choosing an image.

    python -m experiments.probe_v47   # about 10 min of demos, then about 25 min per seed
"""

from __future__ import annotations

from pathlib import Path

from experiments import probe_v44, probe_v45
from experiments.probe_v37 import LR, STEPS
from experiments.probes import probe_main
from experiments.study import ROOT, Scale, collect_demos, demo_parts

ARM, BASE = "bc-depth", probe_v44.ARM
SEEDS = probe_v45.SEEDS
V44_OUT = probe_v45.V44_OUT


def run_probe(out: Path, s: Scale, workers: int, seeds: tuple[int, ...] = SEEDS) -> None:
    w = ["--workers", str(workers)]
    gray = collect_demos(probe_v44.STUDY_OUT, "demos", demo_parts(s), s, w)
    depth = collect_demos(out, "demos-depth", demo_parts(s), s, w, image="depth")
    for seed in seeds:  # seed by seed, each beside its control, so a stopped probe has pairs
        probe_v44.run_seed(V44_OUT, s, workers, gray, seed)  # the control; done if it ran
        probe_v44.run_seed(out, s, workers, depth, seed, ARM)


def write_probe(out: Path, docs: Path, s: Scale, base_out: Path = V44_OUT) -> Path:
    head = [
        "# Probe v47: depth on today's recipe",
        "",
        "Written by `python -m experiments.probe_v47` from a real run on a 2-core CPU.",
        "",
        f"`{ARM}` is probe v44's `{BASE}` recipe (study v6's BC, then {STEPS} steps of 64, "
        f"cosine from {LR:g}, the last step's weights, bf16) on each seed, on study v6's 800 "
        "flights flown again with `--image depth` (the same scenes, expert and DART noise; "
        "the frames are inverse depth instead of gray). `bc-bf16` is the gray recipe "
        "(probe v44's). Each flies in the image it was trained on.",
    ]
    return probe_v45.write_beside(out, docs, s, ARM, "probe_v47", head, "depth",
                                  "depth_closes", base_out, {"image": "depth"},
                                  yes="closes more of the gap than gray.",
                                  no="does not close more of the gap than gray.")  # fmt: skip


def main() -> None:
    probe_main(__doc__, run_probe, write_probe, ROOT / "out" / "probe-v47", SEEDS, scale="v6")


if __name__ == "__main__":
    main()
