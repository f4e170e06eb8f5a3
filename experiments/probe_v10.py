"""Probe v10 (issue 13): does more training data lift unseen shapes? With consistent labels
(probe v9) BC and DAgger still plateau at about 60-72% held-out, and the anchors train on
about 100k frames where probe v9's BC had 15.7k (200 DART flights). Here probe v9's
`bc-taut-long` recipe is rerun on four times as many flights of the same two training
families, once with the same steps (so data is the one change; a quarter of the epochs)
and once with twice the steps. The new flights are collections with seeds 1-3 beside
probe v9's seed 0, so they fly new `columns` and `cylinders` scenes; no held-out shape is
trained on; every arm flies the same suite scenes as probe v9's and the study's.

Arms (seed 0; velocity-free taut-expert labels, cosine rate from 3e-4, batches of 64):
  straight          the obstacle-blind line: the floor on these scenes
  expert            the taut-plan expert itself (the labels' source; the ceiling)
  bc-taut-x4        400 `columns` + 400 `cylinders` flights, 6000 steps
  bc-taut-x4-long   the same data, 12000 steps

    python -m experiments.probe_v10   # about 100 min on 2 cores; it resumes
"""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import numpy as np

from experiments.probe_v7 import SEED
from experiments.probes import probe_main
from experiments.results import (
    ROW_ORDER,
    compute_spent,
    final_losses,
    marked_cell,
    minutes_line,
    probe_table,
    write_probe_docs,
)
from experiments.study import ROOT, SUITES, Scale, collect_demos, evaluate, pretrain

COPIES = 4  # collections per family (seeds 0..3): four times probe v9's flights
FAMILIES = ("columns", "cylinders")
DEMOS = f"demos-free-x{COPIES}"
STEPS = {"bc-taut-x4": 6000, "bc-taut-x4-long": 12000}  # arm -> BC steps
ARMS = ("straight", "expert", *STEPS)
REFERENCE = "bc-taut-long"  # probe v9's arm: the same recipe on seed 0's flights alone


def run_probe(out: Path, s: Scale, workers: int) -> None:
    w = ["--workers", str(workers)]
    evaluate(out, "straight", SEED, "straight", SUITES, s, workers)
    evaluate(out, "expert", SEED, "expert", SUITES, s, workers)
    for arm in STEPS:
        evaluate(out, arm, SEED, str(build_bc(out, arm, s, w)), SUITES, s, workers)


def build_bc(out: Path, arm: str, s: Scale, w: list[str]) -> Path:
    parts = tuple((family, k) for family in FAMILIES for k in range(COPIES))
    labels = replace(s, velocity_gain=0.0)
    demos = collect_demos(out, DEMOS, parts, labels, w, prefix="demos-free")
    recipe = replace(s, bc_steps=STEPS[arm], bc_schedule="cosine")
    return pretrain(out, out / f"{arm}-s{SEED}", demos, recipe, SEED)


def write_probe(out: Path, docs: Path, s: Scale) -> Path:
    arms, table = probe_table(out, ARMS)
    frames = _frames(out / DEMOS)
    v9 = _read(docs / "probe_v9.json")
    lines = [
        "# Probe v10: four times the training flights",
        "",
        "Written by `python -m experiments.probe_v10` from a real run on a 2-core CPU.",
        "",
        f"Success, seed 0, {s.eval_episodes} episodes per row (Wilson 95% interval). Each BC "
        f"arm is probe v9's `{REFERENCE}` recipe (velocity-free taut-expert labels, DART "
        f"noise {s.noise}, cosine rate from {s.bc_lr}, batches of 64) on "
        f"{COPIES * s.demos_per_family} `columns` + {COPIES * s.demos_per_family} `cylinders` "
        f"flights ({frames or '?'} frames) instead of {s.demos_per_family} + "
        f"{s.demos_per_family}; steps: "
        + ", ".join(f"`{a}` {n}" for a, n in STEPS.items())
        + ". **Bold**: better than the obstacle-blind line on that row; *(≤ straight)*: not.",
        "",
        *table,
        *reference(v9, arms["straight"]["rows"]),
    ]
    losses = final_losses(out, {arm: f"{arm}-s{SEED}" for arm in STEPS})
    old = v9.get("losses", {}).get(REFERENCE)
    lines += ["", "BC loss (MSE to the expert's label) at the last step: training batches, "
              f"held-out demo episodes (probe v9's `{REFERENCE}` in brackets):", ""]  # fmt: skip
    was = f" ({old['train_loss']:.4f}, {old['val_loss']:.4f})" if old else ""
    for arm, m in losses.items():
        lines.append(f"- {arm}: step {m['step']}, {m['train_loss']:.4f}, {m['val_loss']:.4f}{was}")
    minutes = compute_spent(out)
    lines += ["", minutes_line(minutes, "Wall-clock minutes per kind of command")]
    data = {"arms": arms, "losses": losses, "frames": frames, "minutes": minutes}
    return write_probe_docs(docs, "probe_v10", lines, data)


def reference(v9: dict, straight: dict) -> list[str]:
    """Probe v9's run of the recipe on a quarter of the flights, as it recorded it (the
    same suite scenes), marked against this run's straight line."""
    rows = v9.get("arms", {}).get(REFERENCE, {}).get("rows", {})
    if not rows:
        return []
    cells = [marked_cell(rows[r], straight[r]) if r in rows else "" for r in ROW_ORDER]
    held = [v["success_rate"] for r, v in rows.items() if r.startswith("heldout/")]
    return [
        "",
        f"Probe v9's `{REFERENCE}` (seed 0's flights alone, 6000 steps):",
        "",
        "| arm | " + " | ".join(ROW_ORDER) + " | held-out mean |",
        "|---|" + "---|" * (len(ROW_ORDER) + 1),
        f"| {REFERENCE} (v9) | " + " | ".join(cells) + f" | {100 * np.mean(held):.0f}% |",
    ]


def _frames(dataset: Path) -> int | None:
    info = _read(dataset / "meta" / "info.json")
    return info.get("total_frames")


def _read(path: Path) -> dict:
    return json.loads(path.read_text()) if path.exists() else {}


def main() -> None:
    probe_main(__doc__, run_probe, write_probe, ROOT / "out" / "probe-v10")


if __name__ == "__main__":
    main()
