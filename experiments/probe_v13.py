"""Probe v13 (issue 13): does BC train long enough? The shipped policy's BC
(`bc-taut-wide`, probe v10) ran 6000 steps of 64 on the wide demos' 15.8k frames: about
24 epochs, where the anchors train 100-150. Probe v7 found 3000 -> 6000 steps worth 6-34
held-out points, and at 6000 the demo validation loss (0.0064) was still three times the
training loss (0.0021). Here, on the same demos and seed:

  bc-wide-12k       probe v10's recipe at 12000 steps (the cosine schedule stretched)
  dagger-12k-it2    round 1 of the shipped policy's DAgger (2 iterations of 30 learner
                    flights on `cylinders`, +1 m per iteration, 1000 updates, relabelled
                    at 0.35 m, the same seeds and scenes) from bc-wide-12k: the shipped
                    policy's chain with the one change

BC keeps its best-validation weights and stops after 30 evaluations without improvement,
as every BC run here does. The references are probe v10's 6000-step BC on seed 0 and the
shipped policy as probe v12 evaluated it, on the same suite scenes. No held-out shape is
trained on.

    python -m experiments.probe_v13   # about 85 min on 2 cores; it resumes
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

from experiments import probe_v10, probe_v12
from experiments.probe_v7 import SEED
from experiments.probes import probe_main
from experiments.results import (
    compute_spent,
    exit_faces,
    flight_rates,
    heldout_by_seed,
    learner_success,
    left_bounds_line,
    minutes_line,
    probe_table,
    read_json,
    write_probe_docs,
)
from experiments.study import ROOT, SUITES, Round, Scale, collect_demos, dagger_rounds, evaluate
from experiments.study import pretrain as run_pretrain
from toolkit.agents.checkpoint import read_metrics

BC_ARM, STEPS = "bc-wide-12k", 12000
DAGGER = "dagger-12k"
REFERENCE_BC = probe_v10.WIDE_ARM  # its seed 0 ran 6000 steps


def run_probe(out: Path, s: Scale, workers: int) -> None:
    w = ["--workers", str(workers)]
    demos = wide_demos(out, s, w)
    evaluate(out, "straight", SEED, "straight", SUITES, s, workers)
    recipe = replace(s, bc_steps=steps(s), bc_schedule="cosine")
    bc = run_pretrain(out, out / f"{BC_ARM}-s{SEED}", demos, recipe, SEED)
    evaluate(out, BC_ARM, SEED, str(bc), SUITES, s, workers)
    c = probe_v12.chain_scale(s, (round_one(s),))
    run = dagger_rounds(out, bc, demos, c, SEED, w, name=DAGGER)
    evaluate(out, dagger_arm(s), SEED, str(run), SUITES, s, workers)


def wide_demos(
    out: Path,
    s: Scale,
    w: list[str],
    families: tuple[str, ...] = probe_v10.FAMILIES,
    image: str = "gray",
) -> Path:
    """Probe v10's wide demos (the shipped policy's): 100 `columns` + 100 `cylinders` DART
    flights, velocity-free labels from the 0.35 m expert. Other `families` (the same
    labels, 100 flights each on collect seed 0, so the same flights of a family they
    share) merge into demos-wide-mix-<the families joined by dashes>. Other `image` kinds
    render the same flights into names ending -<image>."""
    labels = replace(s, velocity_gain=0.0, expert_margin=probe_v10.WIDE)
    name, prefix = probe_v10.demos_of(REFERENCE_BC)
    if families != probe_v10.FAMILIES:
        name = f"{name}-mix-{'-'.join(families)}"
    if image != "gray":
        name, prefix = f"{name}-{image}", f"{prefix}-{image}"
    parts = tuple((f, 0) for f in families)
    return collect_demos(out, name, parts, labels, w, image=image, prefix=prefix)


def round_one(s: Scale) -> Round:
    """The shipped policy's round 1 (the study's first round, on `cylinders`)."""
    return replace(s.rounds[0], family="cylinders")


def dagger_arm(s: Scale) -> str:
    return f"{DAGGER}-it{s.rounds[0].iterations}"


def steps(s: Scale) -> int:
    """12000 at full scale; the smoke scale keeps its own tiny count."""
    return STEPS if s.bc_steps == Scale.bc_steps else s.bc_steps


def val_losses(run: Path) -> dict[str, float | int] | None:
    """The BC run's best demo validation loss and its step, its last step, and its
    validation loss at step 6000 (where the reference run ended; mid-schedule here)."""
    metrics = read_metrics(run)
    rows = [m for m in metrics if "val_loss" in m]
    if not rows:
        return None
    best = min(rows, key=lambda m: m["val_loss"])
    at = {m["step"]: m["val_loss"] for m in rows}
    # a resumed run logs the steps since its last checkpoint twice: keep the later row
    per_step = {m["step"]: m for m in metrics if "samples_per_s" in m}
    bc = read_json(run / "config.json").get("bc", {})
    samples = bc.get("batch_size", 64) * bc.get("eval_every", 100)  # per metrics row
    seconds = sum(samples / m["samples_per_s"] for m in per_step.values())
    out = {
        "best_val_loss": best["val_loss"],
        "best_step": best["step"],
        "train_loss_at_best": best["train_loss"],
        "last_step": rows[-1]["step"],
        "minutes": round(seconds / 60, 1),
    }
    if 6000 in at:
        out["val_loss_at_6000"] = at[6000]
    return out


def write_probe(out: Path, docs: Path, s: Scale) -> Path:
    arms, table = probe_table(out, ("straight", BC_ARM, dagger_arm(s)))
    v10, v12 = read_json(docs / "probe_v10.json"), read_json(docs / "probe_v12.json")
    straight = arms["straight"]["rows"]
    lines = [
        "# Probe v13: BC at twice the steps",
        "",
        "Written by `python -m experiments.probe_v13` from a real run on a 2-core CPU.",
        "",
        f"`{BC_ARM}` is probe v10's `{REFERENCE_BC}` recipe (100 `columns` + 100 "
        f"`cylinders` DART flights labelled by the {probe_v10.WIDE} m expert, batches of 64, "
        f"cosine rate from {s.bc_lr}, BC seed {SEED}) at {steps(s)} steps in place of 6000. "
        f"`{dagger_arm(s)}` is the shipped policy's DAgger round 1 (the same seeds and scenes) "
        f"from `{BC_ARM}`. "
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
    loss = val_losses(out / f"{BC_ARM}-s{SEED}")
    lines += ["", "Demo validation loss (MSE to the expert's label on held-back demo "
              "episodes; BC keeps the best weights):", ""]  # fmt: skip
    old = v10.get("losses", {}).get(REFERENCE_BC)
    if old:
        lines.append(
            f"- {REFERENCE_BC} (6000 steps): last {old['val_loss']:.4f} at step {old['step']}"
        )
    if loss:
        m = loss
        mid = f"; {m['val_loss_at_6000']:.4f} at step 6000" if "val_loss_at_6000" in m else ""
        lines.append(f"- {BC_ARM}: best {m['best_val_loss']:.4f} at step {m['best_step']} "
                     f"(training loss {m['train_loss_at_best']:.4f}; ran to step "
                     f"{m['last_step']} in {m['minutes']:g} min){mid}")  # fmt: skip
    tail, minutes = chain_lines(out, docs, DAGGER, arms)
    lines += tail
    held = {a: heldout_by_seed(out, a).get(SEED) for a in (BC_ARM, dagger_arm(s))}
    data_held = {a: x for a, x in held.items() if x is not None}
    data = {"arms": arms, "losses": {BC_ARM: loss} if loss else {}, "heldout": data_held,
            "minutes": minutes}  # fmt: skip
    return write_probe_docs(docs, "probe_v13", lines, data)


def seed_loss_lines(out: Path, bc: str, seeds: tuple[int, ...]) -> tuple[list[str], dict]:
    """A line per BC seed on its best demo validation loss, and those seeds' losses."""
    loss = {k: val_losses(out / f"{bc}-s{k}") for k in seeds}
    loss = {k: m for k, m in loss.items() if m}
    lines = [f"- {bc} (seed {k}): best {m['best_val_loss']:.4f} at step {m['best_step']} "
             f"(training loss {m['train_loss_at_best']:.4f}; ran to step {m['last_step']} in "
             f"{m['minutes']:g} min)" for k, m in loss.items()]  # fmt: skip
    return lines, loss


def by_seed_lines(
    out: Path, docs: Path, bc: str, dagger: str, brackets: str, dagger_whose: str
) -> tuple[list[str], dict[str, dict]]:
    """Held-out mean of rows seed by seed for a BC arm and its DAgger round 1, each seed
    beside probe v10's BC and probe v11's round 1 on it; also returns the arms' numbers."""
    v10, v11 = read_json(docs / "probe_v10.json"), read_json(docs / "probe_v11.json")
    refs = {bc: (v10.get("wide_by_seed", {}), f"probe v10's `{REFERENCE_BC}`"),
            dagger: (v11.get("by_seed", {}).get("dagger-wide-it2", {}), dagger_whose)}  # fmt: skip
    held = {arm: heldout_by_seed(out, arm) for arm in refs}
    lines = ["", f"Held-out mean of rows, seed by seed (in brackets {brackets}, on the same "
             "seed):", ""]  # fmt: skip
    for arm, by_seed in held.items():
        ref, whose = refs[arm]
        cells = [f"seed {k} {100 * x:.0f}%" + (f" ({100 * ref[str(k)]:.0f}%)" if str(k) in ref
                 else "") for k, x in sorted(by_seed.items())]  # fmt: skip
        if cells:
            lines.append(f"- {arm}: " + ", ".join(cells) + f"; brackets: {whose}")
    return lines, held


def chain_lines(
    out: Path, docs: Path, dagger: str, arms: dict[str, dict], seeds: tuple[int, ...] = (SEED,)
) -> tuple[list[str], dict[str, float]]:
    """The doc lines that follow a BC arm's losses: `dagger`'s round-1 learner flights per
    seed beside probe v11's on that seed (on seed 0 the shipped policy's), the failures of
    every arm but `straight` that left the flight volume, and the compute spent (also
    returned)."""
    lines = []
    v11 = read_json(docs / "probe_v11.json").get("learner_success", {})
    for seed in seeds:
        flights = learner_success(out, dagger, seed, 1).get(1)
        if not flights:
            continue
        rates = flight_rates({1: flights})
        ref = v11.get(str(seed), {}).get("1")
        if ref:
            whose = "the shipped policy's" if seed == SEED else f"probe v11's seed-{seed}"
            rates += f" ({whose} round 1: {flight_rates({1: ref})})"
        on = f", seed {seed}" if len(seeds) > 1 else ""
        lines += ["", f"`{dagger}`'s learner-flight success per iteration on new training "
                  f"scenes{on}: {rates}"]  # fmt: skip
    lines += ["", "Failed flights that crashed out of the flight volume rather than into an "
              "obstacle, all rows pooled, and the bounds they crossed:", ""]  # fmt: skip
    lines += [f"- {a}: {left_bounds_line(p)}{probe_v12.faces(exit_faces(out, a))}"
              for a, p in arms.items() if a != "straight"]  # fmt: skip
    minutes = compute_spent(out)
    lines += ["", minutes_line(minutes, "Wall-clock minutes per kind of command") + " A "
              "resumed command's row times its last part only; the BC's whole time is on its "
              "loss line above."]  # fmt: skip
    return lines, minutes


def main() -> None:
    probe_main(__doc__, run_probe, write_probe, ROOT / "out" / "probe-v13")


if __name__ == "__main__":
    main()
