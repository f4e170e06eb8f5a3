"""Probe v7 (issue 13): does the wider training family lift the kind of policy we ship? The
shipped policy is BC on labels with the expert's velocity term (no DAgger: with that term
DAgger collapses, docs/probe_v4.md). Probe v6 found that `forest` lifts velocity-free BC by
about 20 points held-out. Here the shipped recipe's demos (`columns` + `cylinders`, velocity
gain 0.5) become `columns` + `forest`, everything else as the study's BC: as many DART
flights, 3000 steps. No held-out shape is trained on, and every arm flies the same suite
scenes as the study's.

Arms:
  straight       the obstacle-blind line (seed 0): the floor on these scenes
  shipped        the policy in models/, evaluated as it is
  bc-vel         the shipped kind of BC rebuilt: demos from `columns` + `cylinders` (seed 0)
  bc-forest-vel  the same BC on demos from `columns` + `forest` (every seed given)

    python -m experiments.probe_v7   # about 60 min on 2 cores; it resumes
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

from experiments.results import (
    _heldout_mean,
    _seed_episodes,
    compute_spent,
    minutes_line,
    pool,
    probe_main,
    probe_table,
    write_probe_docs,
)
from experiments.study import ROOT, SHIPPED, SUITES, Scale, collect_demos, evaluate, pretrain

SEEDS = (0, 1)
ARMS = ("straight", "shipped", "bc-vel", "bc-forest-vel")
VELOCITY_GAIN = 0.5  # the shipped policy's labels


def run_probe(out: Path, s: Scale, workers: int, seeds: tuple[int, ...] = SEEDS) -> None:
    """The floor and the shipped policy first, then the forest arm seed by seed, then the
    rebuilt baseline on seed 0 (the cheapest to leave out when time runs short)."""
    w = ["--workers", str(workers)]
    evaluate(out, "straight", 0, "straight", SUITES, s, workers)
    evaluate(out, "shipped", 0, str(SHIPPED), SUITES, s, workers)
    vel = replace(s, velocity_gain=VELOCITY_GAIN)
    chains = [("-forest", "forest", seed) for seed in seeds] + [("", "cylinders", 0)]
    for arm, family, seed in chains:
        demos = collect_demos(out, f"demos-columns-{family}", (("columns", 0), (family, 0)), vel, w)
        bc = pretrain(out, out / f"bc{arm}-vel-s{seed}", demos, s, seed)
        evaluate(out, f"bc{arm}-vel", seed, str(bc), SUITES, s, workers)


def write_probe(out: Path, docs: Path, s: Scale) -> Path:
    arms, table = probe_table(out, ARMS)
    lines = [
        "# Probe v7: the wider training family under the shipped policy's labels",
        "",
        "Written by `python -m experiments.probe_v7` from a real run on a 2-core CPU, "
        f"{s.eval_episodes} episodes per row and seed (Wilson 95% interval, pooled over the "
        "seeds that ran). Every BC arm is the study's BC recipe on DART demos labelled with "
        f"the expert's velocity term (gain {VELOCITY_GAIN}), as the shipped policy's were; "
        "`bc-forest-vel` flies `forest` instead of `cylinders` scenes. **Bold**: better "
        "than the obstacle-blind line on that row; *(≤ straight)*: not.",
        "",
        *table,
    ]
    per_seed = {
        a: {k: _heldout_mean(pool([v])) for k, v in _seed_episodes(out, a).items()} for a in arms
    }
    lines += ["", "Held-out mean of rows, seed by seed:", ""]
    lines += [
        f"- {a}: " + ", ".join(f"seed {k} {100 * x:.0f}%" for k, x in v.items())
        for a, v in per_seed.items()
    ]
    minutes = compute_spent(out)
    lines += ["", minutes_line(minutes, "Wall-clock minutes per kind of command")]
    data = {"arms": arms, "per_seed": per_seed, "minutes": minutes}
    return write_probe_docs(docs, "probe_v7", lines, data)


def main() -> None:
    probe_main(__doc__, run_probe, write_probe, ROOT / "out" / "probe-v7", seeds=SEEDS)


if __name__ == "__main__":
    main()
