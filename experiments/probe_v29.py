"""Probe v29 (issue 13): can a longer, looser `ours` step move the shipped policy?
In probe v28 the study's `ours` step (3000 env steps, anchor weight 10) left the shipped
policy where it was: its evaluations on held-out boxes during fine-tuning never moved, and
seed 0's fine-tuned policy flew 76% of the fresh held-out scenes, as the shipped policy
does. Here the same step runs four times as long (12000 env steps, evaluated every 2000)
with the anchor to the starting policy ten times looser (weight 1); the TD3+BC term (0.4),
the warm-start, the demos and everything else are probe v28's, on DDPG seeds 0 and 1, each
fine-tuned policy flying probe v28's 60 scenes per suite row. It runs in probe v28's
directory and shares its demos.

Decided before the run, the rules of probe v28: at least the shipped policy's 76% fresh
held-out pooled over the seeds, no evaluation during fine-tuning more than 5 points below
its start, and 82% fresh held-out with 90% fresh moved-start on one seed to replace the
shipped policy.

    python -m experiments.probe_v29   # about 26 min per seed on 2 cores; it resumes
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

from experiments import probe_v28
from experiments.probes import probe_main
from experiments.study import ROOT, Scale

PREFIX = "long-"  # runs long-warmstart-sN and long-ours-sN, arm long-ours
SEEDS = probe_v28.SEEDS
LONGER = 4  # times the study's env steps
LOOSER = 10  # the anchor weight divided by this


def longer(s: Scale) -> Scale:
    return replace(
        s,
        finetune_env_steps=LONGER * s.finetune_env_steps,
        finetune_eval_every=2 * s.finetune_eval_every,
        finetune_anchor_weight=s.finetune_anchor_weight / LOOSER,
    )


def run_probe(out: Path, s: Scale, workers: int, seeds: tuple[int, ...] = SEEDS) -> None:
    probe_v28.run_probe(out, longer(s), workers, seeds, prefix=PREFIX)


def write_probe(out: Path, docs: Path, s: Scale) -> Path:
    s = longer(s)
    what = (
        f"a longer, looser `ours` step ({s.finetune_env_steps} env steps, anchor weight "
        f"{s.finetune_anchor_weight:g})"
    )
    return probe_v28.write_fine_tune_probe(
        out, docs, s, "probe_v29", "a longer, looser `ours` step", what, prefix=PREFIX
    )


def main() -> None:
    probe_main(__doc__, run_probe, write_probe, ROOT / "out" / "probe-v28", seeds=SEEDS)


if __name__ == "__main__":
    main()
