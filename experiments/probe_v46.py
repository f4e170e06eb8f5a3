"""Probe v46 (issue 13): a third training cycle. Study v6's BC early-stops after about 11
epochs of its 800 flights. Training on for 8000 more steps (about 8 epochs) on a fresh
cosine from 2e-4, `bc-more`, gained 5 points held-out (probe v38) although its validation
loss did not move, and the anchors train for 100-150 epochs. So one more cycle of the same
kind, on each seed:

  bc-more2  probe v44's `bc-bf16` (study v6's bf16 BC, then 8000 steps), trained on for
            another 8000 steps of 64 on the same 800 flights, cosine from 2e-4 again,
            the last step's weights, bf16

against `bc-bf16` itself. Both fly the first 60 scenes of every suite row: `(seen)` pools
the first 20, `(fresh)` the other 40. The data, the scenes and the expert are unchanged:
the one lever is the training budget (about 27 epochs against 19).

Decided before the run, on the fresh scenes: the third cycle is worth adopting if
`bc-more2` beats `bc-bf16` on the held-out mean of rows on at least two of the three seeds
and by at least 3 points pooled. Reported beside the rule, not part of it: each arm's last
training and validation loss.

    python -m experiments.probe_v46   # about 15 min per seed once probe v44 has run
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace
from pathlib import Path

from experiments import probe_v40, probe_v44, probe_v45
from experiments.probe_v37 import LR, STEPS
from experiments.probes import probe_main
from experiments.study import ROOT, SUITES, Scale, collect_demos, demo_parts, evaluate, pretrain
from toolkit.agents.checkpoint import read_metrics

ARM, BASE = "bc-more2", probe_v44.ARM
SEEDS = probe_v45.SEEDS
V44_OUT = probe_v45.V44_OUT


def run_probe(out: Path, s: Scale, workers: int, seeds: tuple[int, ...] = SEEDS) -> None:
    train_on_beside_v44(out, s, workers, seeds, ARM, lambda seed: V44_OUT / f"{BASE}-s{seed}",
                        base_out=V44_OUT)  # fmt: skip


def train_on_beside_v44(
    out: Path, s: Scale, workers: int, seeds: tuple[int, ...], arm: str,
    init: Callable[[int], Path], *extra: str, base_out: Path,
) -> None:  # fmt: skip
    """Seed by seed, probe v44's control under `base_out` (done if it ran), then `arm`:
    `init(seed)` trained on for another cycle (probe v37's steps and rate, the last step's
    weights, bf16, and `extra` flags) on study v6's flights, evaluated. A stopped probe has
    whole pairs."""
    demos = collect_demos(
        probe_v44.STUDY_OUT, "demos", demo_parts(s), s, ["--workers", str(workers)]
    )
    for seed in seeds:
        probe_v44.run_seed(base_out, s, workers, demos, seed)
        run = pretrain(out, out / f"{arm}-s{seed}", demos, replace(s, bc_steps=STEPS, bc_lr=LR),
                       seed, "--init", str(init(seed)), "--keep", "last", *extra,
                       *probe_v44.BF16)  # fmt: skip
        evaluate(out, arm, seed, str(run), SUITES, probe_v40.flights(s), workers)


def last_losses(run: Path) -> dict[str, float]:
    """The run's last logged training and validation loss."""
    row = [r for r in read_metrics(run) if "val_loss" in r][-1]
    return {"train": row["train_loss"], "val": row["val_loss"]}


def flown_losses(runs: tuple[tuple[str, Path], ...]) -> dict[str, dict[str, float]]:
    """`ARM-sK` -> its last losses, for each (arm, out) run that flew its evaluation (a
    stopped run's log is not its last word)."""
    return {f"{a}-s{k}": last_losses(o / f"{a}-s{k}") for a, o in runs
            for k in SEEDS if (o / "eval" / f"{a}-{k}").exists()
            and (o / f"{a}-s{k}" / "metrics.jsonl").exists()}  # fmt: skip


def loss_text(losses: dict[str, dict[str, float]]) -> str:
    return "; ".join(f"`{r}` {v['train']:.4f}, {v['val']:.4f}" for r, v in losses.items())


def write_probe(out: Path, docs: Path, s: Scale, base_out: Path = V44_OUT) -> Path:
    losses = flown_losses(((ARM, out), (BASE, base_out)))
    head = [
        "# Probe v46: a third training cycle",
        "",
        "Written by `python -m experiments.probe_v46` from a real run on a 2-core CPU.",
        "",
        f"`{ARM}` is probe v44's `{BASE}` (study v6's bf16 BC, then {STEPS} steps) on each "
        f"seed, trained on for another {STEPS} steps of 64 on the same 800 flights (cosine "
        f"from {LR:g} again, the last step's weights, bf16). `{BASE}` is itself. The last "
        f"logged loss of each run (training, validation): {loss_text(losses)}.",
    ]
    return probe_v45.write_beside(out, docs, s, ARM, "probe_v46", head, "the third cycle",
                                  "third_cycle", base_out, {"last_loss": losses})  # fmt: skip


def main() -> None:
    probe_main(__doc__, run_probe, write_probe, ROOT / "out" / "probe-v46", SEEDS, scale="v6")


if __name__ == "__main__":
    main()
