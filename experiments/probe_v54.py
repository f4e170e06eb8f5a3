"""Probe v54 (issue 13): the turning camera with the state and action in its frame. Probe
v53's `bc-yaw` flew the turning camera (`--yaw velocity`) 13 points under `bc-more`'s held
one on seed 0 (73% against 86% fresh held-out), with the same validation error: it lost
in closed loop. Its actor read the state and wrote the action in the world's frame while
the picture turned with the flight, so "an obstacle on the left of the picture" meant a
different world command at every heading, a rotation the network had to learn from 800
flights. Here the actor reads and writes in the velocity frame (`toolkit pretrain --frame
velocity`: velocity, goal - position and the command turned about the vertical to the
horizontal velocity's heading, pulled toward the goal at rest), close to where the
turning camera looks, so a picture means the same command at any heading. On seeds 0-2:

  bc-yaw-frame  probe v53's `bc-yaw` recipe (probe v40's `bc-more`: study v6's BC from
                scratch, then 8000 more steps, cosine from 2e-4, the last step's
                weights; fp32) on study v6's 800 flights re-flown with the turning camera,
                the first cycle with `--frame velocity` (the second keeps its network)

against probe v40's `bc-more` (the held camera, the world frame), as probe v53 did.
`bc-yaw-frame` flies the first 60 scenes of every suite row: `(seen)` pools the first 20,
`(fresh)` the other 40, which no pick has seen.

Decided before the run, on the fresh scenes (probe v53's rule):
- the turning camera in its own frame is worth adopting if `bc-yaw-frame` beats `bc-more`
  on the held-out mean of rows on at least two of the three seeds and by at least 3
  points pooled;
- then it replaces the shipped policy if it also beats the shipped recipe (probe v35's
  seeds) on at least two seeds and by at least 2 points pooled, and its seed 0 flies probe
  v27's bar (82% fresh held-out, 90% fresh moved-start).
Reported beside the rule, not part of it: `bc-yaw` (probe v53, the same flights in the
world frame) seed by seed, which says whether the frame is what the turning camera lost;
the walls row; how many of the 13 walls scenes that every `bc-more` seed failed
`bc-yaw-frame` flies. No held-out shape is trained on.

    python -m experiments.probe_v54   # about 17 min of demos, then about 60 min per seed
"""

from __future__ import annotations

from pathlib import Path

from experiments import probe_v53
from experiments.probe_v37 import LR, STEPS
from experiments.probes import probe_main
from experiments.results import read_json
from experiments.study import ROOT, Scale

ARM = "bc-yaw-frame"
SEEDS = probe_v53.SEEDS
FRAME = ("--frame", "velocity")


def run_probe(out: Path, s: Scale, workers: int, seeds: tuple[int, ...] = SEEDS) -> None:
    probe_v53.run_probe(out, s, workers, seeds, ARM, FRAME)


def write_probe(out: Path, docs: Path, s: Scale) -> Path:
    head = [
        "# Probe v54: the turning camera in its own frame",
        "",
        "Written by `python -m experiments.probe_v54` from a real run on a 2-core CPU.",
        "",
        f"`{ARM}` is probe v53's `{probe_v53.ARM}` recipe (probe v40's `{probe_v53.BASE}`: "
        f"study v6's BC from scratch, then {STEPS} more steps of 64, cosine from {LR:g}, the "
        "last step's weights; fp32) on study v6's 800 flights re-flown with `--yaw "
        "velocity`, with the actor's state and action in the velocity frame (`--frame "
        "velocity`: velocity, goal - position and the command turned about the vertical to "
        "the horizontal velocity's heading, near the turning camera's). It flies with the "
        f"turning camera. `{probe_v53.ARM}` is the same in the world frame (probe v53's), "
        f"`{probe_v53.BASE}` the held camera (probe v40's). " + probe_v53.intro(s),
    ]
    v53 = read_json(docs / "probe_v53.json")
    return probe_v53.write_turning(
        out, docs, s, "probe_v54", head, ARM, "frame_adds",
        "the turning camera in its own frame", {probe_v53.ARM: v53},
    )  # fmt: skip


def main() -> None:
    probe_main(__doc__, run_probe, write_probe, ROOT / "out" / "probe-v54", SEEDS, scale="v6")


if __name__ == "__main__":
    main()
