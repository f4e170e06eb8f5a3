"""Probe v51 (issue 13): training flights under stronger DART noise. Every demo since the
study's first flew with the executed command perturbed by noise of std 0.15 (DART), so the
expert's labels cover states about that far off its own line. The policy's flights stray
further: most of its crashes come within a few steps of an obstacle it saw. Here 400 more
training flights fly under noise of std 0.3, twice as far off, with the same expert
labelling every state: 200 `columns` and 200 `cylinders`, collect seeds 4-5 (probe v45's
parts; the study's 800 use seeds 0-3). On each seed:

  bc-dart3  probe v44's bf16 BC (study v6's recipe), then `bc-more`'s 8000 steps (cosine
            from 2e-4, the last step's weights) on study v6's 800 flights plus those 400

against probe v44's `bc-bf16`, the same 8000 steps from the same BC on the 800 alone. Probe
v45 added 400 flights of other heights the same way (+0.5 points pooled), and probe v37
800 more at noise 0.15 (no gain), so more flights alone are not what this measures. Both
fly the first 60 scenes of every suite row: `(seen)` pools the first 20, `(fresh)` the other
40. No held-out shape is trained on.

Decided before the run, on the fresh scenes: the noisier flights are worth adopting if
`bc-dart3` beats `bc-bf16` on the held-out mean of rows on at least two of the three seeds
and by at least 3 points pooled.

    python -m experiments.probe_v51   # about 10 min of demos, then about 20 min per seed
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

from experiments import probe_v44, probe_v45
from experiments.probe_v37 import LR, STEPS
from experiments.probes import probe_main
from experiments.study import ROOT, Scale, collect_demos, demo_parts

ARM, BASE = "bc-dart3", probe_v44.ARM
SEEDS = probe_v45.SEEDS
NOISE = 0.3  # std of the executed command's noise on the new flights (the study's: 0.15)
V44_OUT = probe_v45.V44_OUT


def run_probe(out: Path, s: Scale, workers: int, seeds: tuple[int, ...] = SEEDS) -> None:
    w = ["--workers", str(workers)]
    demos = collect_demos(probe_v44.STUDY_OUT, "demos", demo_parts(s), s, w)
    noisy = replace(s, noise=NOISE)
    new = collect_demos(out, "demos-dart3", probe_v45.NEW_PARTS, noisy, w, prefix="dart3")
    probe_v45.train_on_more_flights(out, s, workers, seeds, ARM, demos, new)


def write_probe(out: Path, docs: Path, s: Scale, base_out: Path = V44_OUT) -> Path:
    head = [
        "# Probe v51: training flights under stronger DART noise",
        "",
        "Written by `python -m experiments.probe_v51` from a real run on a 2-core CPU.",
        "",
        f"`{ARM}` is probe v44's bf16 BC (study v6's recipe) on each seed, trained on for "
        f"{STEPS} more steps of 64 (cosine from {LR:g}, the last step's weights) on study "
        f"v6's 800 flights (DART noise {s.noise:g}) plus 400 more under noise {NOISE:g} "
        "(collect seeds 4-5 of `columns` and `cylinders`, the same expert labelling every "
        f"state). `{BASE}` is the same steps from the same BC on the 800 alone (probe v44's).",
    ]
    what = "adding the noisier flights"
    return probe_v45.write_beside(out, docs, s, ARM, "probe_v51", head, what, "dart3", base_out,
                                  {"noise": NOISE})  # fmt: skip


def main() -> None:
    probe_main(__doc__, run_probe, write_probe, ROOT / "out" / "probe-v51", SEEDS, scale="v6")


if __name__ == "__main__":
    main()
