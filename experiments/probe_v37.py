"""Probe v37 (issue 13): twice the demos. Probe v34 found that four times the demo flights
(200 -> 800) lifted BC's held-out mean from 55-62% to 77-84%, and study v6 measured that
DAgger no longer adds to BC at 800 flights. The 800-flight BC's validation loss plateaus
near 0.0034 while its training loss falls to 0.0017: it runs out of data, not of steps.
800 flights are about 63k frames; the anchors train on 90-110k. Here each seed's study v6
BC run goes on, one thing new, on 1600 flights: study v6's 800 and 800 more (collect seeds
4-7 of `columns` and `cylinders`, the same expert and DART noise).

  bc2x      study v6's `bc-sK`, then 8000 more BC steps (cosine from 2e-4, the last step's
            weights kept) on the 1600 flights
  bc-more   the control, seed 0 only: the same 8000 steps on study v6's 800 flights alone,
            so that what more steps buy is not put down to more data

All fly the study's scenes (the first 20 per suite row), beside study v6's `bc` (its
`bc-sK` runs as they are). Decided before the run: twice the demos is worth adopting if
`bc2x` beats study v6's `bc` on the held-out mean of rows on at least two of the three
seeds and by at least 3 points pooled over them, and beats `bc-more` on seed 0. No
held-out shape is trained on.

    python -m experiments.probe_v37   # about 15 min of demos, then 20-25 min per seed

The BC runs and demos are study v6's, under out/study-v6 (the same commands, so they are
found done there; on a fresh machine they are trained again, about 45 min per seed).
"""

from __future__ import annotations

import tempfile
from dataclasses import replace
from pathlib import Path

from experiments import records
from experiments.probes import probe_main
from experiments.results import (
    episodes_by_seed,
    pool,
    pool_arms,
    pooled_table,
    seed_table,
    seed_verdict,
    with_minutes,
    write_probe_docs,
)
from experiments.study import (
    ROOT,
    SUITES,
    Scale,
    collect_demos,
    demo_parts,
    evaluate,
    pretrain,
    toolkit,
)

ARM, CONTROL = "bc2x", "bc-more"
SEEDS = (0, 1, 2)
CONTROL_SEEDS = (0,)
NEW_PARTS = tuple((f, k) for f in ("columns", "cylinders") for k in range(4, 8))
STEPS, LR = 8000, 2e-4
STUDY_OUT = ROOT / "out" / "study-v6"  # the study's BC runs and demos
STUDY = ROOT / "docs" / "study-v6"  # its committed records: the arms compared against
GAIN = 0.03  # pooled held-out mean that twice the demos must add, set before the run


def more_bc(
    out: Path, name: str, bc: Path, demos: Path, s: Scale, seed: int, workers: int,
    runs: Path | None = None,
) -> None:  # fmt: skip
    """`bc` trained on for STEPS more steps on `demos` (the run under `runs`, default
    `out`), then evaluated as arm `name`."""
    run = train_on(out, (runs or out) / f"{name}-s{seed}", bc, demos, s, seed)
    evaluate(out, name, seed, str(run), SUITES, s, workers)


def train_on(out: Path, run: Path, bc: Path, demos: Path, s: Scale, seed: int) -> Path:
    """`bc` trained on for STEPS more steps on `demos` into `run` (logged under `out`)."""
    pretrain(out, run, demos, replace(s, bc_steps=STEPS, bc_lr=LR), seed,
             "--init", str(bc), "--keep", "last")  # fmt: skip
    return run


def run_probe(out: Path, s: Scale, workers: int, seeds: tuple[int, ...] = SEEDS) -> None:
    w = ["--workers", str(workers)]
    demos = collect_demos(STUDY_OUT, "demos", demo_parts(s), s, w)
    new = collect_demos(out, "demos-new", NEW_PARTS, s, w)
    both = out / "demos-2x"
    if not (both / "meta" / "info.json").exists():
        toolkit(out, "dataset", "merge", str(both), str(demos), str(new))
    for seed in seeds:  # seed by seed, so a stopped probe has whole seeds
        bc = pretrain(STUDY_OUT, STUDY_OUT / f"bc-s{seed}", demos, s, seed)
        more_bc(out, ARM, bc, both, s, seed, workers)
    for seed in (k for k in CONTROL_SEEDS if k in seeds):
        more_bc(out, CONTROL, STUDY_OUT / f"bc-s{seed}", demos, s, seed, workers)


def write_probe(out: Path, docs: Path, s: Scale) -> Path:
    with tempfile.TemporaryDirectory() as tmp:
        records.restore(STUDY, Path(tmp))
        study = {a: episodes_by_seed(Path(tmp), a) for a in ("straight", "bc")}
    ours = {a: episodes_by_seed(out, a) for a in (ARM, CONTROL)}
    seeds = sorted(ours[ARM])
    arms = {"bc": study["bc"], ARM: ours[ARM]}
    pooled = {"straight": pool(list(study["straight"].values()))}
    pooled |= pool_arms(arms, seeds)
    arms[CONTROL] = ours[CONTROL]
    for k in sorted(ours[CONTROL]):
        pooled[f"{CONTROL} (seed {k})"] = pool([ours[CONTROL][k]])
    lines = [
        "# Probe v37: twice the demos",
        "",
        "Written by `python -m experiments.probe_v37` from a real run on a 2-core CPU.",
        "",
        f"`{ARM}` is study v6's BC run on each seed (800 DART flights) trained on for "
        f"{STEPS} more steps of 64 (cosine from {LR:g}, the last step's weights) on 1600 "
        "flights: those 800 and 800 more (collect seeds 4-7 of `columns` and `cylinders`, "
        f"the same expert and noise). `{CONTROL}` is the same {STEPS} steps on the 800 "
        "alone. `bc` and `straight` are study v6's, on the same scenes "
        f"({s.eval_episodes} per suite row), pooled over seeds {', '.join(map(str, seeds))}. "
        "Success (Wilson 95% interval). **Bold**: better than the obstacle-blind line; "
        "*(≤ straight)*: not.",
        "",
        *pooled_table(pooled),
        "",
        "Held-out mean of rows, seed by seed:",
        "",
    ]
    mean, table = seed_table(arms, seeds)
    lines += table
    data: dict = {"pooled": pooled, "heldout_by_seed": mean, "gain_at": GAIN}
    verdict = seed_verdict(mean, pooled, ARM, "bc", seeds, SEEDS, GAIN)
    if verdict is not None:
        wins, gain = verdict["wins"], verdict["gain"]
        control = all(k in mean[CONTROL] for k in CONTROL_SEEDS)
        beats = control and all(mean[ARM][k] > mean[CONTROL][k] for k in CONTROL_SEEDS)
        adopt = verdict["adopt"] and beats
        data |= {"wins": wins, "gain": gain, "beats_control": beats, "adopt": adopt}
        lines += [
            "",
            f"The rule set before the run: `{ARM}` beats study v6's `bc` on the held-out "
            f"mean on at least two of the {len(SEEDS)} seeds, by at least {100 * GAIN:.0f} "
            f"points pooled, and beats `{CONTROL}` on seed "
            f"{', '.join(map(str, CONTROL_SEEDS))}. It wins on {wins} of {len(seeds)} seeds, "
            f"{100 * gain:+.1f} points pooled, and "
            + ("beats" if beats else "does not beat" if control else "has no")
            + f" `{CONTROL}`: twice the demos "
            + ("is worth adopting." if adopt else "is not adopted.")
            + ("" if len(seeds) == len(SEEDS) else " (Not all seeds have run.)"),
        ]
    with_minutes(out, lines, data)
    return write_probe_docs(docs, "probe_v37", lines, data)


def main() -> None:
    probe_main(__doc__, run_probe, write_probe, ROOT / "out" / "probe-v37", SEEDS, scale="v6")


if __name__ == "__main__":
    main()
