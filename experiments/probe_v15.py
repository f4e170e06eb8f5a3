"""Probe v15 (issue 13): does a third training family close BC's generalisation gap?
Probes v13 and v14 found that neither more BC steps nor camera augmentation lowers the
validation loss on held-back demos of the training families, nor lifts held-out success;
probe v10 found four times the flights of the same two families worth nothing at the
default expert margin. What is left is scene-level variety. Here the shipped policy's
demos (100 `columns` + 100 `cylinders` DART flights, 0.35 m expert) gain 100 `forest`
flights with the same labels: cylinders again (no held-out shape is trained on), but each
scene draws its own density (0.5-2.5x) and size scale (0.6-1.8x), from sparse to thick.

  bc-wide-forest     probe v10's recipe (6000 steps, cosine rate from 3e-4) on the 300
                     flights: the flights are the one change, at two thirds the epochs.
                     BC seeds 0 and 1 on the same demos, as probe v10 ran its arm
  dagger-forest-it2  round 1 of the shipped policy's DAgger (2 iterations of 30 learner
                     flights on `cylinders`, +1 m per iteration, 1000 updates, relabelled
                     at 0.35 m) from each BC seed, on the scenes that probe v11's round 1
                     flew on that seed, retraining on the 300 flights plus its own

The data grows with the variety (1.5x the frames), so a gain here is variety or size;
probe v10's x4 arm is the reading on size alone. The references are probe v10's BC and
probe v11's round 1 on seeds 0 and 1 (the same recipes on the 200 flights; seed 0's round
1 is the shipped policy) and the shipped policy as probe v12 evaluated it, on the same
suite scenes.

    python -m experiments.probe_v15   # about 110 min on 2 cores; it resumes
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

FAMILIES = (*probe_v10.FAMILIES, "forest")
BC_ARM = "bc-wide-forest"
DAGGER = "dagger-forest"
REFERENCE_BC = probe_v10.WIDE_ARM  # the same recipe on the first two families
BC_SEEDS = probe_v10.WIDE_SEEDS  # probe v10 and v11 ran these; BC and its round 1 per seed


def run_probe(out: Path, s: Scale, workers: int) -> None:
    w = ["--workers", str(workers)]
    demos = probe_v13.wide_demos(out, s, w, FAMILIES)
    evaluate(out, "straight", SEED, "straight", SUITES, s, workers)
    recipe = replace(s, bc_steps=wide_steps(s), bc_schedule="cosine")
    c = probe_v12.chain_scale(s, (probe_v13.round_one(s),))
    for seed in BC_SEEDS:  # the second seed: is a reading more than one run's luck?
        bc = run_pretrain(out, out / f"{BC_ARM}-s{seed}", demos, recipe, seed)
        evaluate(out, BC_ARM, seed, str(bc), SUITES, s, workers)
        run = dagger_rounds(out, bc, demos, c, seed, w, name=DAGGER)
        evaluate(out, dagger_arm(s), seed, str(run), SUITES, s, workers)


def dagger_arm(s: Scale) -> str:
    return f"{DAGGER}-it{s.rounds[0].iterations}"


def collected(out: Path, family: str) -> dict:
    """A wide collection's summary: episodes, frames and attempt outcomes."""
    return read_json(out / f"demos-wide-{family}" / "collect.json").get("complete", {})


def write_probe(out: Path, docs: Path, s: Scale) -> Path:
    arms, table = probe_table(out, ("straight", BC_ARM, dagger_arm(s)))
    v10, v12 = read_json(docs / "probe_v10.json"), read_json(docs / "probe_v12.json")
    straight = arms["straight"]["rows"]
    lines = [
        "# Probe v15: a third training family",
        "",
        "Written by `python -m experiments.probe_v15` from a real run on a 2-core CPU.",
        "",
        f"`{BC_ARM}` is probe v10's `{REFERENCE_BC}` recipe ({wide_steps(s)} steps of 64, cosine "
        f"rate from {s.bc_lr}; velocity-free labels from the "
        f"{probe_v10.WIDE} m expert) on its 100 `columns` + 100 `cylinders` DART flights "
        "and 100 `forest` flights (cylinders at a density and size scale drawn per scene). "
        f"`{dagger_arm(s)}` is the shipped policy's DAgger round 1 (the seeds and scenes of "
        f"probe v11's round 1 on each seed) from each BC seed's `{BC_ARM}`. "
        f"Success, {s.eval_episodes} episodes per row and seed (Wilson 95% interval); "
        f"both arms pool the seeds that ran (of {', '.join(map(str, BC_SEEDS))}). "
        "**Bold**: better than the obstacle-blind line on that row; *(≤ straight)*: not.",
        "",
        *table,
        *probe_v10.reference(
            v12,
            straight,
            "shipped",
            "probe v10's BC on 200 flights, then this DAgger round; probe v12's evaluation",
            source="v12",
        ),
    ]
    seed_lines, held = probe_v13.by_seed_lines(
        out,
        docs,
        BC_ARM,
        dagger_arm(s),
        "the same recipe on the `columns` and `cylinders` flights alone",
        "probe v11's round 1 from it",
    )
    lines += seed_lines
    per_family = {f: collected(out, f) for f in FAMILIES}
    lines += ["", "The demos, per family (DART attempts; a crashed one is not kept):", ""]
    for f, c in per_family.items():
        if c:
            crashed = c.get("outcomes", {}).get("crash", 0)
            lines.append(f"- {f}: {c.get('episodes')} flights, {c.get('frames')} frames, "
                         f"{crashed} of {c.get('attempts')} attempts crashed")  # fmt: skip
    loss_lines, loss = probe_v13.seed_loss_lines(out, BC_ARM, BC_SEEDS)
    lines += ["", "Demo validation loss (MSE to the expert's label on held-back demo "
              "episodes, which here include `forest` flights, so the two are not the same "
              "measure; BC keeps the best weights):", ""]  # fmt: skip
    old = v10.get("losses", {}).get(REFERENCE_BC)
    if old:
        lines.append(f"- {REFERENCE_BC} (seed 0): last {old['val_loss']:.4f} at step "
                     f"{old['step']} (training loss {old['train_loss']:.4f})")  # fmt: skip
    lines += loss_lines
    tail, minutes = probe_v13.chain_lines(out, docs, DAGGER, arms, BC_SEEDS)
    lines += tail
    data = {"arms": arms, "demos": per_family, "losses": {BC_ARM: loss},
            "heldout_by_seed": {a: x for a, x in held.items() if x},
            "minutes": minutes}  # fmt: skip
    return write_probe_docs(docs, "probe_v15", lines, data)


def main() -> None:
    probe_main(__doc__, run_probe, write_probe, ROOT / "out" / "probe-v15")


if __name__ == "__main__":
    main()
