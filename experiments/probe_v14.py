"""Probe v14 (issue 13): does camera augmentation close BC's generalisation gap? The shipped
policy's BC (`bc-taut-wide`, probe v10; 6000 steps on the wide demos' 15.8k frames) ended
with a demo validation loss of 0.0064, three times its training loss. Probe v13 trained it
twice as long: the validation loss stopped falling near step 4000 while the training loss
fell to 0.0008, and held-out success did not rise: more steps fit the demos closer
without flying better. Here, on the same demos and seed:

  bc-wide-aug       probe v10's recipe (6000 steps, cosine rate) with `--augment`:
                    brightness and contrast +-15%, sensor noise and shifts of up to 4 px
  dagger-aug-it2    round 1 of the shipped policy's DAgger (as in probe v13: 2 iterations
                    of 30 learner flights on `cylinders`, +1 m per iteration, 1000 updates,
                    relabelled at 0.35 m, the same seeds and scenes) from bc-wide-aug.
                    Retraining keeps DAgger's own recipe (no augmentation), so the chain
                    differs from the shipped one in its BC only
  ensemble-lineages the shipped policy and dagger-aug-it2 as one policy flying their mean
                    command (`toolkit ensemble`; chosen before dagger-aug-it2 was
                    evaluated). Probe v12's ensemble of one lineage's chain ends did not
                    beat its best member; these two members come from different BCs

BC keeps its best-validation weights (validation frames are not augmented). The references
are probe v10's BC on seed 0, probe v13's 12000-step BC and the shipped policy as probe v12
evaluated it, on the same suite scenes. No held-out shape is trained on.

    python -m experiments.probe_v14   # about 65 min on 2 cores; it resumes
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

from experiments import probe_v10, probe_v12, probe_v13
from experiments.probe_v7 import SEED
from experiments.probe_v10 import wide_steps
from experiments.probes import probe_main
from experiments.results import (
    heldout_by_seed,
    probe_table,
    read_json,
    write_probe_docs,
)
from experiments.study import (
    ROOT,
    SHIPPED,
    SUITES,
    Scale,
    dagger_rounds,
    evaluate,
    toolkit,
)
from experiments.study import pretrain as run_pretrain

BC_ARM = "bc-wide-aug"
DAGGER = "dagger-aug"
ENSEMBLE = "ensemble-lineages"  # shipped + DAGGER's end, chosen up front
REFERENCE_BC = probe_v10.WIDE_ARM  # its seed 0: the same recipe without augmentation


def run_probe(out: Path, s: Scale, workers: int) -> None:
    w = ["--workers", str(workers)]
    demos = probe_v13.wide_demos(out, s, w)
    evaluate(out, "straight", SEED, "straight", SUITES, s, workers)
    recipe = replace(s, bc_steps=wide_steps(s), bc_schedule="cosine")
    bc = run_pretrain(out, out / f"{BC_ARM}-s{SEED}", demos, recipe, SEED, "--augment")
    evaluate(out, BC_ARM, SEED, str(bc), SUITES, s, workers)
    c = probe_v12.chain_scale(s, (probe_v13.round_one(s),))
    run = dagger_rounds(out, bc, demos, c, SEED, w, name=DAGGER)
    evaluate(out, dagger_arm(s), SEED, str(run), SUITES, s, workers)
    # Do policies from two BCs err apart? (probe v12's one-lineage ensemble did not gain)
    toolkit(out, "ensemble", str(SHIPPED), str(run), "--out", str(out / ENSEMBLE))
    evaluate(out, ENSEMBLE, SEED, str(out / ENSEMBLE), SUITES, s, workers)


def dagger_arm(s: Scale) -> str:
    return f"{DAGGER}-it{s.rounds[0].iterations}"


def write_probe(out: Path, docs: Path, s: Scale) -> Path:
    arms, table = probe_table(out, ("straight", BC_ARM, dagger_arm(s), ENSEMBLE))
    v10, v12, v13 = (read_json(docs / f"probe_v{k}.json") for k in (10, 12, 13))
    straight = arms["straight"]["rows"]
    lines = [
        "# Probe v14: BC with camera augmentation",
        "",
        "Written by `python -m experiments.probe_v14` from a real run on a 2-core CPU.",
        "",
        f"`{BC_ARM}` is probe v10's `{REFERENCE_BC}` recipe (100 `columns` + 100 "
        f"`cylinders` DART flights labelled by the {probe_v10.WIDE} m expert, {wide_steps(s)} "
        f"steps of 64, cosine rate from {s.bc_lr}, BC seed {SEED}) with `--augment` "
        "(brightness and contrast ±15%, sensor noise, shifts of up to 4 px). "
        f"`{dagger_arm(s)}` is the shipped policy's DAgger round 1 (the same seeds and scenes, "
        f"retrained without augmentation) from `{BC_ARM}`. `{ENSEMBLE}` flies the mean "
        f"command of the shipped policy and `{dagger_arm(s)}` (chosen before "
        f"`{dagger_arm(s)}` was evaluated). "
        f"Success, seed {SEED}, {s.eval_episodes} episodes per row (Wilson 95% interval). "
        "**Bold**: better than the obstacle-blind line on that row; *(≤ straight)*: not.",
        "",
        *table,
        *probe_v10.reference(
            v12,
            straight,
            "shipped",
            "probe v10's BC unaugmented, then this DAgger round; probe v12's evaluation",
            source="v12",
        ),
        *probe_v10.reference(
            v13, straight, probe_v13.BC_ARM, "probe v10's BC at 12000 steps", source="v13"
        ),
    ]
    ref = v10.get("wide_by_seed", {}).get(str(SEED))
    if ref is not None:
        lines += ["", f"Probe v10's `{REFERENCE_BC}` seed {SEED} (the same recipe without "
                  f"augmentation) flew {100 * ref:.0f}% held-out (mean of rows) on these "
                  "scenes."]  # fmt: skip
    loss = probe_v13.val_losses(out / f"{BC_ARM}-s{SEED}")
    lines += ["", "Demo validation loss (MSE to the expert's label on held-back, "
              "unaugmented demo episodes; BC keeps the best weights):", ""]  # fmt: skip
    old = v10.get("losses", {}).get(REFERENCE_BC)
    if old:
        lines.append(f"- {REFERENCE_BC}: last {old['val_loss']:.4f} at step {old['step']} "
                     f"(training loss {old['train_loss']:.4f})")  # fmt: skip
    if loss:
        m = loss
        lines.append(f"- {BC_ARM}: best {m['best_val_loss']:.4f} at step {m['best_step']} "
                     f"(training loss {m['train_loss_at_best']:.4f}, on augmented frames; "
                     f"ran to step {m['last_step']} in {m['minutes']:g} min)")  # fmt: skip
    tail, minutes = probe_v13.chain_lines(out, docs, DAGGER, arms)
    lines += tail
    held = {a: heldout_by_seed(out, a).get(SEED) for a in (BC_ARM, dagger_arm(s), ENSEMBLE)}
    data = {"arms": arms, "losses": {BC_ARM: loss} if loss else {},
            "heldout": {a: x for a, x in held.items() if x is not None},
            "minutes": minutes}  # fmt: skip
    return write_probe_docs(docs, "probe_v14", lines, data)


def main() -> None:
    probe_main(__doc__, run_probe, write_probe, ROOT / "out" / "probe-v14")


if __name__ == "__main__":
    main()
