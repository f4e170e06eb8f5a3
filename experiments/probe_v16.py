"""Probe v16 (issue 13): does learning depth from gray frames lift BC on unseen shapes?
Probes v13-v15 changed the steps, the camera augmentation and the scene variety; each
left BC's demo validation loss where it was and moved its held-out success by 8 points at
most. The study's depth arm (inverse-depth frames in place of gray) flew 69% held-out
against gray's 64% on the same seeds, which hints that geometry is what transfers from
cylinders to boxes and walls. The policy we ship sees gray, so here gray BC gains an
auxiliary target: a linear head on the CNN's per-frame features predicts the same frame's
inverse depth max-pooled over 8x8-pixel cells (9x16 numbers: the nearest obstacle in each
cell), rendered by a depth collection of the same flights. The head is dropped after training:
the actor flies from gray alone.

  bc-depthaux        probe v10's recipe (6000 steps, cosine rate from 3e-4) on the
                     shipped policy's demos (100 `columns` + 100 `cylinders` DART flights,
                     0.35 m expert), plus the depth head's MSE at weight 1; BC seeds 0
                     and 1, as probe v10 ran its arm
  dagger-depthaux-it2  round 1 of the shipped policy's DAgger (2 iterations of 30 learner
                     flights on `cylinders`, +1 m per iteration, 1000 updates, relabelled
                     at 0.35 m, no depth head) from seed 0's BC: the shipped policy's chain
                     with the one change at its start

The demos, the BC seeds, the validation episodes and the suite scenes are probe v10's, so
its `bc-taut-wide` (69% and 62% held-out) and its demo validation loss are the reference;
on seed 0 the DAgger round is the shipped policy's (77%).

    python -m experiments.probe_v16   # about 95 min on 2 cores; it resumes
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

from experiments import probe_v10, probe_v12, probe_v13
from experiments.probe_v7 import SEED
from experiments.probe_v10 import wide_steps
from experiments.probes import probe_main
from experiments.results import probe_table, read_json, write_probe_docs
from experiments.study import ROOT, SUITES, Scale, dagger_rounds, evaluate
from experiments.study import pretrain as run_pretrain
from toolkit.agents.checkpoint import read_metrics

BC_ARM = "bc-depthaux"
DAGGER = "dagger-depthaux"
REFERENCE_BC = probe_v10.WIDE_ARM  # the same recipe without the head
BC_SEEDS = probe_v10.WIDE_SEEDS
WEIGHT = 1.0  # the head's MSE beside the BC loss: not tuned


def run_probe(out: Path, s: Scale, workers: int) -> None:
    w = ["--workers", str(workers)]
    demos = probe_v13.wide_demos(out, s, w)
    depth = probe_v13.wide_demos(out, s, w, image="depth")
    evaluate(out, "straight", SEED, "straight", SUITES, s, workers)
    recipe = replace(s, bc_steps=wide_steps(s), bc_schedule="cosine")
    aux = ("--depth-aux", str(depth), "--depth-weight", str(WEIGHT))
    bcs = {}
    for seed in BC_SEEDS:
        bcs[seed] = run_pretrain(out, out / f"{BC_ARM}-s{seed}", demos, recipe, seed, *aux)
        evaluate(out, BC_ARM, seed, str(bcs[seed]), SUITES, s, workers)
    c = probe_v12.chain_scale(s, (probe_v13.round_one(s),))
    run = dagger_rounds(out, bcs[SEED], demos, c, SEED, w, name=DAGGER)
    evaluate(out, dagger_arm(s), SEED, str(run), SUITES, s, workers)


def dagger_arm(s: Scale) -> str:
    return f"{DAGGER}-it{s.rounds[0].iterations}"


def losses(run: Path) -> dict | None:
    """probe_v13.val_losses, with the depth head's loss over the last logged steps."""
    loss = probe_v13.val_losses(run)
    depth = [m["depth_loss"] for m in read_metrics(run) if "depth_loss" in m]
    if loss and depth:
        loss = {**loss, "first_depth_loss": depth[0], "last_depth_loss": depth[-1]}
    return loss


def write_probe(out: Path, docs: Path, s: Scale) -> Path:
    arms, table = probe_table(out, ("straight", BC_ARM, dagger_arm(s)))
    v10, v12 = read_json(docs / "probe_v10.json"), read_json(docs / "probe_v12.json")
    straight = arms["straight"]["rows"]
    lines = [
        "# Probe v16: an auxiliary depth head on gray BC",
        "",
        "Written by `python -m experiments.probe_v16` from a real run on a 2-core CPU.",
        "",
        f"`{BC_ARM}` is probe v10's `{REFERENCE_BC}` recipe ({wide_steps(s)} steps of 64, cosine "
        f"rate from {s.bc_lr}; 100 `columns` + 100 `cylinders` DART flights, velocity-free "
        f"labels from the {probe_v10.WIDE} m expert) with one change: a linear head on the "
        "CNN's per-frame features learns each frame's inverse depth max-pooled over 8x8 "
        "pixels, from a depth collection of the same flights, its MSE added at weight "
        f"{WEIGHT:g}. The actor flies from gray frames alone. `{dagger_arm(s)}` is the "
        "shipped policy's DAgger round 1 (probe v11's seed-0 scenes, no depth head) from "
        f"seed {SEED}'s `{BC_ARM}`. Success, {s.eval_episodes} episodes per row and seed "
        f"(Wilson 95% interval); the BC arm pools seeds {', '.join(map(str, BC_SEEDS))}. "
        "**Bold**: better than the obstacle-blind line on that row; *(≤ straight)*: not.",
        "",
        *table,
        *probe_v10.reference(
            v12,
            straight,
            "shipped",
            "probe v10's BC, then this DAgger round; probe v12's evaluation",
            source="v12",
        ),
    ]
    seed_lines, held = probe_v13.by_seed_lines(
        out,
        docs,
        BC_ARM,
        dagger_arm(s),
        "the same recipe without the depth head",
        "probe v11's round 1 from it (the shipped policy)",
    )
    lines += seed_lines
    loss = {k: losses(out / f"{BC_ARM}-s{k}") for k in BC_SEEDS}
    loss = {k: m for k, m in loss.items() if m}
    lines += ["", "Demo validation loss (MSE to the expert's label on the held-back demo "
              "episodes that probe v10's seed held back; BC keeps the best weights) and "
              "the depth head's MSE:", ""]  # fmt: skip
    for k, key in enumerate((REFERENCE_BC, f"{REFERENCE_BC} (seed 1)")):  # probe v10's keys
        old = v10.get("losses", {}).get(key)
        if old:
            lines.append(f"- {REFERENCE_BC} (seed {k}): last {old['val_loss']:.4f} at step "
                         f"{old['step']} (training loss {old['train_loss']:.4f})")  # fmt: skip
    for k, m in loss.items():
        line = (f"- {BC_ARM} (seed {k}): best {m['best_val_loss']:.4f} at step "
                f"{m['best_step']} (training loss {m['train_loss_at_best']:.4f}; ran to "
                f"step {m['last_step']} in {m['minutes']:g} min)")  # fmt: skip
        if "last_depth_loss" in m:
            line += (f"; depth MSE {m['first_depth_loss']:.4f} over the first logged steps, "
                     f"{m['last_depth_loss']:.4f} over the last")  # fmt: skip
        lines.append(line)
    tail, minutes = probe_v13.chain_lines(out, docs, DAGGER, arms)
    lines += tail
    data = {"arms": arms, "losses": {BC_ARM: loss}, "weight": WEIGHT,
            "heldout_by_seed": {a: x for a, x in held.items() if x},
            "minutes": minutes}  # fmt: skip
    return write_probe_docs(docs, "probe_v16", lines, data)


def main() -> None:
    probe_main(__doc__, run_probe, write_probe, ROOT / "out" / "probe-v16")


if __name__ == "__main__":
    main()
