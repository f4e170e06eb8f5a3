"""Probe v13 (issue 13): does BC train long enough? The shipped policy's BC
(`bc-taut-wide`, probe v10) ran 6000 steps of 64 on the wide demos' 15.8k frames: about
24 epochs, where the anchors train 100-150. Probe v7 found 3000 -> 6000 steps worth 6-34
held-out points, and at 6000 the demo validation loss (0.0064) was still three times the
training loss (0.0021): the net fits its demos better than it generalises from them.
Augmentation (`--augment`) lost 10 points in probe v4, on BC that ran 3000 steps. Here,
on the same demos and seed:

  bc-wide-12k       probe v10's recipe at 12000 steps (the cosine schedule stretched)
  dagger-12k-it2    round 1 of the shipped policy's DAgger (2 iterations of 30 learner
                    flights on `cylinders`, +1 m per iteration, 1000 updates, relabelled
                    at 0.35 m, the same seeds and scenes) from bc-wide-12k: the shipped
                    policy's chain with the one change
  bc-wide-aug       probe v10's recipe (6000 steps) with camera-like augmentation
                    (brightness, contrast, noise, shifts): against the gap between the
                    training and validation losses

BC keeps its best-validation weights and stops after 30 evaluations without improvement,
as every BC run here does. The references are probe v10's 6000-step BC on seed 0 and the
shipped policy as probe v12 evaluated it, on the same suite scenes. No held-out shape is
trained on.

    python -m experiments.probe_v13   # about 110 min on 2 cores; it resumes
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

from experiments import probe_v10, probe_v12
from experiments.probe_v7 import SEED
from experiments.probes import probe_main
from experiments.results import (
    compute_spent,
    heldout_by_seed,
    left_bounds_line,
    minutes_line,
    probe_table,
    read_json,
    write_probe_docs,
)
from experiments.study import ROOT, SUITES, Round, Scale, collect_demos, dagger_rounds, evaluate
from experiments.study import pretrain as run_pretrain
from toolkit.agents.checkpoint import read_metrics

# arm -> (BC steps, extra BC flags)
ARMS_BC = {"bc-wide-12k": (12000, ()), "bc-wide-aug": (6000, ("--augment",))}
DAGGER = "dagger-12k"
REFERENCE_BC = probe_v10.WIDE_ARM  # its seed 0 ran 6000 steps


def run_probe(out: Path, s: Scale, workers: int) -> None:
    w = ["--workers", str(workers)]
    labels = replace(s, velocity_gain=0.0, expert_margin=probe_v10.WIDE)
    name, prefix = probe_v10.demos_of(REFERENCE_BC)
    demos = collect_demos(
        out, name, tuple((f, 0) for f in probe_v10.FAMILIES), labels, w, prefix=prefix
    )
    evaluate(out, "straight", SEED, "straight", SUITES, s, workers)
    # The long arm, its DAgger round, then the augmented arm: the shipped chain with the
    # one change first, so a stopped probe has the answer to its main question.
    bc = train_bc(out, "bc-wide-12k", demos, s, workers)
    c = probe_v12.chain_scale(s, (round_one(s),))
    run = dagger_rounds(out, bc, demos, c, SEED, w, name=DAGGER)
    evaluate(out, dagger_arm(s), SEED, str(run), SUITES, s, workers)
    train_bc(out, "bc-wide-aug", demos, s, workers)


def train_bc(out: Path, arm: str, demos: Path, s: Scale, workers: int) -> Path:
    _, extra = ARMS_BC[arm]
    recipe = replace(s, bc_steps=steps(s, arm), bc_schedule="cosine")
    run = run_pretrain(out, out / f"{arm}-s{SEED}", demos, recipe, SEED, *extra)
    evaluate(out, arm, SEED, str(run), SUITES, s, workers)
    return run


def round_one(s: Scale) -> Round:
    """The shipped policy's round 1 (the study's first round, on `cylinders`)."""
    return replace(s.rounds[0], family="cylinders")


def dagger_arm(s: Scale) -> str:
    return f"{DAGGER}-it{s.rounds[0].iterations}"


def steps(s: Scale, arm: str) -> int:
    """The arm's BC steps at full scale; the smoke scale keeps its own tiny count."""
    return ARMS_BC[arm][0] if s.bc_steps == Scale.bc_steps else s.bc_steps


def val_losses(run: Path) -> dict[str, float | int] | None:
    """The BC run's best demo validation loss and its step, its last step, and its
    validation loss at step 6000 (where the reference run ended; mid-schedule here)."""
    rows = [m for m in read_metrics(run) if "val_loss" in m]
    if not rows:
        return None
    best = min(rows, key=lambda m: m["val_loss"])
    at = {m["step"]: m["val_loss"] for m in rows}
    out = {
        "best_val_loss": best["val_loss"],
        "best_step": best["step"],
        "last_step": rows[-1]["step"],
    }
    if 6000 in at:
        out["val_loss_at_6000"] = at[6000]
    return out


def write_probe(out: Path, docs: Path, s: Scale) -> Path:
    arms, table = probe_table(out, ("straight", *ARMS_BC, dagger_arm(s)))
    v10, v12 = read_json(docs / "probe_v10.json"), read_json(docs / "probe_v12.json")
    straight = arms["straight"]["rows"]
    lines = [
        "# Probe v13: BC at twice the steps, and BC with augmentation",
        "",
        "Written by `python -m experiments.probe_v13` from a real run on a 2-core CPU.",
        "",
        f"Both BC arms are probe v10's `{REFERENCE_BC}` recipe (100 `columns` + 100 "
        f"`cylinders` DART flights labelled by the {probe_v10.WIDE} m expert, 6000 steps of "
        f"64, cosine rate from {s.bc_lr}, BC seed {SEED}) with one change: "
        f"`bc-wide-12k` runs {steps(s, 'bc-wide-12k')} steps, `bc-wide-aug` adds "
        f"camera-like augmentation ({steps(s, 'bc-wide-aug')} steps). "
        f"`{dagger_arm(s)}` is the shipped policy's DAgger round 1 (the same seeds and scenes) "
        "from `bc-wide-12k`. "
        f"Success, seed {SEED}, {s.eval_episodes} episodes per row (Wilson 95% interval). "
        "**Bold**: better than the obstacle-blind line on that row; *(≤ straight)*: not.",
        "",
        *table,
        *probe_v10.reference(
            v12,
            straight,
            "shipped",
            "probe v10's 6000-step BC, then this DAgger round; probe v12's evaluation",
            source="v12",
        ),  # fmt: skip
    ]
    ref = v10.get("wide_by_seed", {}).get(str(SEED))
    if ref is not None:
        lines += ["", f"Probe v10's `{REFERENCE_BC}` seed {SEED} (6000 steps) flew "
                  f"{100 * ref:.0f}% held-out (mean of rows) on these scenes."]  # fmt: skip
    losses = {a: val_losses(out / f"{a}-s{SEED}") for a in ARMS_BC}
    lines += ["", "Demo validation loss (MSE to the expert's label on held-back demo "
              "episodes; BC keeps the best weights):", ""]  # fmt: skip
    old = v10.get("losses", {}).get(REFERENCE_BC)
    if old:
        lines.append(
            f"- {REFERENCE_BC} (6000 steps): last {old['val_loss']:.4f} at step {old['step']}"
        )
    for arm, m in losses.items():
        if m:
            mid = f"; {m['val_loss_at_6000']:.4f} at step 6000" if "val_loss_at_6000" in m else ""
            lines.append(f"- {arm}: best {m['best_val_loss']:.4f} at step {m['best_step']} "
                         f"(ran to step {m['last_step']}){mid}")  # fmt: skip
    held = {a: heldout_by_seed(out, a).get(SEED) for a in (*ARMS_BC, dagger_arm(s))}
    data_held = {a: x for a, x in held.items() if x is not None}
    lines += ["", "Failed flights that crashed out of the flight volume rather than into an "
              "obstacle, all rows pooled:", ""]  # fmt: skip
    lines += [f"- {a}: {left_bounds_line(p)}" for a, p in arms.items() if a != "straight"]
    minutes = compute_spent(out)
    lines += ["", minutes_line(minutes, "Wall-clock minutes per kind of command")]
    data = {"arms": arms, "losses": losses, "heldout": data_held,
            "minutes": minutes}  # fmt: skip
    return write_probe_docs(docs, "probe_v13", lines, data)


def main() -> None:
    probe_main(__doc__, run_probe, write_probe, ROOT / "out" / "probe-v13")


if __name__ == "__main__":
    main()
