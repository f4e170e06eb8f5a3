"""Probe v20 (issue 13): do action hypotheses stop the head-on crashes?
The shipped policy's crashes on its own training shape are head-on: on the first 20
`columns` scenes of the train row, each of its 8 crashes struck a column that lay within
11 degrees of its heading one second before, 2-3 m ahead, still flying at the goal and
slowing. That is what one MSE output does where the expert passes an obstacle on either
side: it flies the average of left and right, into the obstacle. Agile Autonomy's student
predicts 3 hypotheses with a score each, trained by relaxed winner-takes-all, and flies the
best-scoring one. Here the shipped recipe runs again with `--modes 3` as its one change:

  bc-modes      probe v10's `bc-taut-wide` recipe (6000 steps, cosine rate from 3e-4, the
                100 `columns` + 100 `cylinders` DART flights, velocity-free labels from the
                0.35 m expert) with 3 hypotheses, BC seeds 0 and 1 as probe v10 ran
  dagger-modes  round 1 of the shipped policy's DAgger (2 iterations of 30 learner flights
                on `cylinders`, +1 m per iteration, 1000 updates, relabelled at 0.35 m) from
                each seed's `bc-modes`, on the scenes probe v11's round 1 flew on that seed

The references are probe v10's BC and probe v11's round 1 on the same seeds (seed 0's
round 1 is the shipped policy), on the same suite scenes. The shipped policy and each
trained arm fly the train row once more with `toolkit eval --expert-labels`, the training
labels' expert labelling every visited state, to see what it asked for before each crash.
Decided before the results: hypotheses count as better only if their round 1 beats the
one-output round 1 on every seed that ran. Each seed's BC and round are evaluated before
the next seed trains, so a short session has whole seeds.

    python -m experiments.probe_v20   # about 45 min per seed on 2 cores; it resumes
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np

from experiments import probe_v10, probe_v12, probe_v13, probe_v18
from experiments.probe_v7 import SEED
from experiments.probe_v10 import wide_steps
from experiments.probes import probe_main
from experiments.results import (
    ROW_ORDER,
    crash_approaches,
    crash_labels,
    episodes_by_seed,
    write_probe_docs,
)
from experiments.study import ROOT, SHIPPED, SUITES, Scale, dagger_rounds, evaluate
from experiments.study import pretrain as run_pretrain

MODES = 3  # Agile Autonomy's
BC_ARM = "bc-modes"
DAGGER = "dagger-modes"
BC_SEEDS = probe_v10.WIDE_SEEDS  # probe v10 and v11 ran these; BC and its round 1 per seed
CRASH_ROW = "train/columns"
LABELLED = "-labelled"  # an evaluation with the expert's labels


def run_probe(out: Path, s: Scale, workers: int, seeds: tuple[int, ...] = BC_SEEDS) -> None:
    w = ["--workers", str(workers)]
    demos = probe_v13.wide_demos(out, s, w)
    evaluate(out, "straight", SEED, "straight", SUITES, s, workers)
    labelled(out, "shipped", SEED, SHIPPED, s, workers)
    recipe = replace(s, bc_steps=wide_steps(s), bc_schedule="cosine")
    c = probe_v12.chain_scale(s, (probe_v13.round_one(s),))
    for seed in seeds:
        bc = run_pretrain(out, out / f"{BC_ARM}-s{seed}", demos, recipe, seed,
                          "--modes", str(MODES))  # fmt: skip
        run = dagger_rounds(out, bc, demos, c, seed, w, name=DAGGER)
        evaluate(out, dagger_arm(s), seed, str(run), SUITES, s, workers)
        evaluate(out, BC_ARM, seed, str(bc), SUITES, s, workers)
        for arm, policy in ((BC_ARM, bc), (dagger_arm(s), run)):
            labelled(out, arm, seed, policy, s, workers)
    labelled(out, "shipped", SEED, SHIPPED, s, workers, ("heldout",))


def labelled(
    out: Path,
    arm: str,
    seed: int,
    policy: Path,
    s: Scale,
    workers: int,
    suites: tuple[str, ...] = ("train",),
) -> None:
    """`suites` again with the training labels' expert labelling every visited state (the
    same flights: labelling does not touch them), as ARM-labelled."""
    evaluate(out, f"{arm}{LABELLED}", seed, str(policy), suites, label_scale(s), workers, True)


def label_scale(s: Scale) -> Scale:
    """`s` with the training labels' expert (probe v10's margin, velocity-free)."""
    return replace(s, expert_margin=probe_v10.WIDE, velocity_gain=0.0)


def dagger_arm(s: Scale) -> str:
    return f"{DAGGER}-it{s.rounds[0].iterations}"


def write_probe(out: Path, docs: Path, s: Scale) -> Path:
    change = (
        f"`--modes {MODES}`: the actor's head gives {MODES} actions and a score for each, "
        "trained by relaxed winner-takes-all (the nearest hypothesis to the label takes "
        "0.95 of its error) with the scores' cross-entropy on the winner, and flies the "
        "top-scoring one."
    )
    arms, lines, held = probe_v18.recipe_head(
        out, docs, s, "Probe v20: the shipped recipe with action hypotheses", "probe_v20",
        (BC_ARM, dagger_arm(s)), change, ("one output", "the same recipe with one output"),
    )  # fmt: skip
    crash_text, crash_data = labelled_crashes(
        out, ("shipped", BC_ARM, dagger_arm(s)), "DAgger's on-policy error; the demo "
        "validation loss below is the same on the expert's own states",
    )  # fmt: skip
    lines += crash_text
    shipped_lines, shipped = shipped_rows(out)
    lines += shipped_lines
    loss_lines, loss = probe_v18.recipe_losses(
        out, docs, BC_ARM, "MSE of the flown action", "one output"
    )
    lines += loss_lines
    lines.append("- the training loss of the hypotheses is their relaxed winner-takes-all "
                 "error plus 0.1 x the scores' cross-entropy, not an MSE")  # fmt: skip
    tail, minutes, misses = probe_v18.recipe_tail(out, docs, DAGGER, arms, (BC_ARM, dagger_arm(s)))
    lines += tail
    data = {"arms": arms, "losses": {BC_ARM: loss},
            "heldout_by_seed": {a: x for a, x in held.items() if x},
            **crash_data,
            "shipped_rows": shipped,
            "far_end_misses": {a: m.round(3).tolist() for a, m in misses.items()},
            "minutes": minutes}  # fmt: skip
    return write_probe_docs(docs, "probe_v20", lines, data)


def labelled_crashes(out: Path, arms: tuple[str, ...], note: str) -> tuple[list[str], dict]:
    """The crash lines and on-policy label error of the arms' labelled evaluations on
    CRASH_ROW (`note` glosses the error's line). Returns (lines, data for the JSON)."""
    crash_arms = [a + LABELLED for a in arms]
    crashes = {a: crash_approaches(out, a, CRASH_ROW) for a in crash_arms}
    labels = {a: crash_labels(out, a, CRASH_ROW) for a in crash_arms}
    lines = crash_lines(crashes, labels)
    label_mse = {a: row_label_mse(out, a, CRASH_ROW) for a in crash_arms}
    found = [f"{a} {x:.3f}" for a, x in label_mse.items() if x is not None]
    if found:
        lines += ["", "The MSE of the flown commands to the expert's labels over every state "
                  f"the arm visited on {CRASH_ROW} ({note}): " + ", ".join(found)]  # fmt: skip
    data = {"crash_approaches": {a: c.round(2).tolist() for a, c in crashes.items()},
            "crash_labels": {a: c.round(3).tolist() for a, c in labels.items()},
            "label_mse": label_mse}  # fmt: skip
    return lines, data


def row_label_mse(out: Path, arm: str, row: str) -> float | None:
    """The mean episode `label_mse` on `row` over the arm's labelled evaluations."""
    found = [e["label_mse"] for eps in episodes_by_seed(out, arm).values() for e in eps
             if e["row"] == row and "label_mse" in e]  # fmt: skip
    return float(np.mean(found)) if found else None


def shipped_rows(out: Path) -> tuple[list[str], dict[str, dict]]:
    """The shipped policy's crashes and label error on every row it flew with labels."""
    arm, rows, data = "shipped" + LABELLED, [], {}
    for row in ROW_ORDER:
        mse = row_label_mse(out, arm, row)
        if mse is None:
            continue
        x = crash_labels(out, arm, row)
        f, side, ef, eside = np.median(x, axis=0) if len(x) else (np.nan,) * 4
        data[row] = {"crashes": len(x), "label_mse": mse,
                     "medians": [round(float(v), 3) for v in (f, side, ef, eside)]}  # fmt: skip
        rows.append(f"| {row} | {len(x)} | {f:.2f} / {side:.2f} | {ef:.2f} / {eside:.2f} | "
                    f"{mse:.3f} |")  # fmt: skip
    if not rows:
        return [], data
    head = ["", "The shipped policy with the training labels' expert labelling every state "
            "it visited, row by row: its crashes into obstacles, what it commanded over the "
            "last second before them against what the labels said (medians, forward / "
            "sideways, units of top speed), and the MSE of its commands to the labels over "
            "every visited state:", "",
            "| row | crashes into obstacles | flown | labels | label MSE |",
            "|---|---|---|---|---|"]  # fmt: skip
    return head + rows, data


def crash_lines(crashes: dict[str, np.ndarray], labels: dict[str, np.ndarray]) -> list[str]:
    """How each arm flew in the last second before its crashes into obstacles, and what the
    expert's labels said there."""
    lines = []
    for a, c in crashes.items():
        if not len(c):
            continue
        lines.append(f"- {a}: {len(c)} crashes; over the last second the flight was a median "
                     f"{np.median(c[:, 0]):.0f} degrees off the direction to the goal, at a "
                     f"median {np.median(c[:, 1]):.1f} m/s (top speed 3), "
                     f"{int((c[:, 0] < 15).sum())} of them within 15 degrees")  # fmt: skip
        x = labels.get(a, np.zeros((0, 4)))
        if len(x):
            f, side, ef, eside = np.median(x, axis=0)
            lines[-1] += (f"; it commanded a median {f:.2f} forward and {side:.2f} sideways "
                          f"(units of top speed) where the expert's labels said {ef:.2f} and "
                          f"{eside:.2f}")  # fmt: skip
    return (
        ["", f"The crashes into obstacles on {CRASH_ROW} (all seeds; the flights that left "
         "the volume are not counted), from the row's evaluation with the training labels' "
         "expert labelling every visited state:", "", *lines]
        if lines
        else []
    )  # fmt: skip


def main() -> None:
    probe_main(__doc__, run_probe, write_probe, ROOT / "out" / "probe-v20", seeds=BC_SEEDS)


if __name__ == "__main__":
    main()
