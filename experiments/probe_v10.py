"""Probe v10 (issue 13): more training data, or labels with more room? With consistent
labels (probe v9) BC and DAgger still plateau at about 60-72% held-out, and nearly every
miss is a collision. Two levers are tried on probe v9's `bc-taut-long` recipe:
- Data. The anchors train on about 100k frames where probe v9's BC had 15.7k (200 DART
  flights). Here BC gets four times as many flights of the same two training families
  (collections with seeds 1-3 beside probe v9's seed 0, so new `columns` and `cylinders`
  scenes) at the same steps: data is the one change, at a quarter of the epochs.
- Room. The expert passes obstacles with 0.14-0.17 m to spare (its lines of sight keep
  0.12 m; the plan 0.2 m), so a learner that errs by a few centimetres hits them. Here
  the labels come from an expert that plans 0.35 m out (`--expert-margin 0.35`; lines of
  sight 0.27 m), on probe v9's 200 flights' scenes.
No held-out shape is trained on; every arm flies the same suite scenes as probe v9's and
the study's.

Arms (seed 0; velocity-free taut-expert labels, cosine rate from 3e-4, batches of 64):
  straight          the obstacle-blind line: the floor on these scenes
  expert            the default taut-plan expert (the labels' source but for bc-taut-wide)
  expert-wide       the 0.35 m expert: bc-taut-wide's labels' source
  bc-taut-x4        400 `columns` + 400 `cylinders` flights, 6000 steps
  bc-taut-wide      100 + 100 flights, labels from the 0.35 m expert, 6000 steps; BC
                    seeds 0 and 1 on the same demos

    python -m experiments.probe_v10   # about 115 min on 2 cores; it resumes
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np

from experiments.probe_v7 import SEED
from experiments.probes import probe_main
from experiments.results import (
    ROW_ORDER,
    compute_spent,
    final_losses,
    heldout_by_seed,
    marked_cell,
    minutes_line,
    probe_table,
    read_json,
    write_probe_docs,
)
from experiments.study import ROOT, SUITES, Scale, collect_demos, evaluate, pretrain

FAMILIES = ("columns", "cylinders")
WIDE = 0.35  # m: bc-taut-wide's expert margin
# arm -> (collections per family, the expert's margin, BC steps), the most telling first
ARMS_BC = {
    "bc-taut-x4": (4, 0.2, 6000),
    "bc-taut-wide": (1, WIDE, 6000),
}
WIDE_ARM = "bc-taut-wide"
WIDE_SEEDS = (0, 1)  # BC seeds of WIDE_ARM (one set of demos)
ARMS = ("straight", "expert", "expert-wide", *ARMS_BC)


def wide_steps(s: Scale) -> int:
    """WIDE_ARM's BC steps at full scale (the recipe the later probes change one thing of);
    the smoke scale keeps its own tiny count."""
    return ARMS_BC[WIDE_ARM][2] if s.bc_steps == Scale.bc_steps else s.bc_steps


REFERENCE = "bc-taut-long"  # probe v9's arm: the same recipe on seed 0's flights alone


def run_probe(out: Path, s: Scale, workers: int) -> None:
    w = ["--workers", str(workers)]
    evaluate(out, "straight", SEED, "straight", SUITES, s, workers)
    evaluate(out, "expert", SEED, "expert", SUITES, s, workers)
    for arm in ARMS_BC:
        evaluate(out, arm, SEED, str(build_bc(out, arm, s, w)), SUITES, s, workers)
        if arm == WIDE_ARM:  # the ceiling of its labels
            wide = replace(s, expert_margin=WIDE)
            evaluate(out, "expert-wide", SEED, "expert", SUITES, wide, workers)
    # A second BC seed on the same demos: is the wide arm's lead more than one run's luck?
    for seed in WIDE_SEEDS[1:]:
        run = build_bc(out, WIDE_ARM, s, w, seed)
        evaluate(out, WIDE_ARM, seed, str(run), SUITES, s, workers)


def demos_of(arm: str) -> tuple[str, str]:
    """(the merged dataset's name, its collections' prefix) for an arm's demos."""
    copies, margin, _ = ARMS_BC[arm]
    if margin == Scale.expert_margin:
        return f"demos-free-x{copies}", "demos-free"
    return "demos-wide", "demos-wide"


def build_bc(out: Path, arm: str, s: Scale, w: list[str], seed: int = SEED) -> Path:
    copies, margin, steps = ARMS_BC[arm]
    parts = tuple((family, k) for family in FAMILIES for k in range(copies))
    labels = replace(s, velocity_gain=0.0, expert_margin=margin)
    name, prefix = demos_of(arm)
    demos = collect_demos(out, name, parts, labels, w, prefix=prefix)
    recipe = replace(s, bc_steps=steps, bc_schedule="cosine")
    return pretrain(out, out / f"{arm}-s{seed}", demos, recipe, seed)


def write_probe(out: Path, docs: Path, s: Scale) -> Path:
    arms, table = probe_table(out, ARMS)
    v9 = read_json(docs / "probe_v9.json")
    frames = {arm: _frames(out / demos_of(arm)[0]) for arm in ARMS_BC}
    flights = {arm: _outcomes(out, demos_of(arm)[1]) for arm in ARMS_BC}
    lines = [
        "# Probe v10: more training flights, or labels with more room",
        "",
        "Written by `python -m experiments.probe_v10` from a real run on a 2-core CPU.",
        "",
        f"Each BC arm is probe v9's `{REFERENCE}` recipe ({s.demos_per_family} `columns` + "
        f"{s.demos_per_family} `cylinders` DART flights at noise {s.noise}, velocity-free "
        f"taut-expert labels, 6000 steps of 64, cosine rate from {s.bc_lr}) with:",
        "",
        "| arm | flights | frames | expert margin (m) | BC steps | DART attempts that crashed |",
        "|---|---|---|---|---|---|",
        *(
            f"| {arm} | {2 * copies * s.demos_per_family} | {frames[arm] or '?'} | {margin} "
            f"| {steps} | {_crashed(flights[arm])} |"
            for arm, (copies, margin, steps) in ARMS_BC.items()
        ),
        "",
        f"Success, seed 0, {s.eval_episodes} episodes per row (Wilson 95% interval); "
        f"`{WIDE_ARM}` pools its BC seeds ({', '.join(map(str, WIDE_SEEDS))}) on the same "
        "demos. **Bold**: better than the obstacle-blind line on that row; *(≤ straight)*: "
        "not.",
        "",
        *table,
        *reference(v9, arms["straight"]["rows"]),
    ]
    by_seed = heldout_by_seed(out, WIDE_ARM)
    if by_seed:
        lines += ["", f"`{WIDE_ARM}`'s held-out mean of rows, BC seed by seed: "
                  + ", ".join(f"seed {k} {100 * x:.0f}%" for k, x in by_seed.items())]  # fmt: skip
    runs = {arm: f"{arm}-s{SEED}" for arm in ARMS_BC}
    runs |= {f"{WIDE_ARM} (seed {k})": f"{WIDE_ARM}-s{k}" for k in WIDE_SEEDS[1:]}
    losses = final_losses(out, runs)
    old = v9.get("losses", {}).get(REFERENCE)
    lines += ["", "BC loss (MSE to the expert's label) at the last step: training batches, "
              f"held-out demo episodes (probe v9's `{REFERENCE}` in brackets):", ""]  # fmt: skip
    was = f" ({old['train_loss']:.4f}, {old['val_loss']:.4f})" if old else ""
    for arm, m in losses.items():
        lines.append(f"- {arm}: step {m['step']}, {m['train_loss']:.4f}, {m['val_loss']:.4f}{was}")
    minutes = compute_spent(out)
    lines += ["", minutes_line(minutes, "Wall-clock minutes per kind of command")]
    data = {"arms": arms, "losses": losses, "frames": frames, "flights": flights,
            "wide_by_seed": by_seed, "minutes": minutes}  # fmt: skip
    return write_probe_docs(docs, "probe_v10", lines, data)


def reference(
    earlier: dict, straight: dict, arm: str = REFERENCE, what: str = "", source: str = "v9"
) -> list[str]:
    """An earlier probe's run of `arm` (by default probe v9's of this probe's recipe), as
    it recorded it (the same suite scenes), marked against this run's straight line."""
    rows = earlier.get("arms", {}).get(arm, {}).get("rows", {})
    if not rows:
        return []
    cells = [marked_cell(rows[r], straight[r]) if r in rows else "" for r in ROW_ORDER]
    held = [v["success_rate"] for r, v in rows.items() if r.startswith("heldout/")]
    what = what or "200 flights, the default expert margin, 6000 steps"
    return [
        "",
        f"Probe {source}'s `{arm}` ({what}):",
        "",
        "| arm | " + " | ".join(ROW_ORDER) + " | held-out mean |",
        "|---|" + "---|" * (len(ROW_ORDER) + 1),
        f"| {arm} ({source}) | " + " | ".join(cells) + f" | {100 * np.mean(held):.0f}% |",
    ]


def _outcomes(out: Path, prefix: str) -> dict[str, int]:
    """Attempt outcomes summed over the collections an arm's demos merge (crashed DART
    flights are dropped from the demos)."""
    total: dict[str, int] = {}
    for path in sorted(out.glob(f"{prefix}-*/collect.json")):
        for k, n in read_json(path).get("complete", {}).get("outcomes", {}).items():
            total[k] = total.get(k, 0) + n
    return total


def _crashed(outcomes: dict[str, int]) -> str:
    attempts = sum(outcomes.values())
    if not attempts:
        return "?"
    return f"{outcomes.get('crash', 0)} of {attempts}"


def _frames(dataset: Path) -> int | None:
    info = read_json(dataset / "meta" / "info.json")
    return info.get("total_frames")


def main() -> None:
    probe_main(__doc__, run_probe, write_probe, ROOT / "out" / "probe-v10")


if __name__ == "__main__":
    main()
