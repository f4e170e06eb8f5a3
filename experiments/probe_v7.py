"""Probe v7 (issue 13): why does today's BC fly worse than the policy we ship? The shipped
policy is study v2's BC (labels with the expert's velocity term, 3000 steps at a constant
3e-4) trained 1000 steps further; study v2's BC flew 62% of held-out scenes over two seeds.
Study v3's BC (velocity-free labels, 3000 steps with warm-up and cosine decay) flew 22%,
and probe v4 put that gap down to the labels. Here the shipped kind of BC is rebuilt on
today's code with one thing changed at a time: the training family (`forest`, which lifted
velocity-free BC by about 20 points in probe v6), the steps, the labels and the rate
schedule. As many DART flights; no held-out shape is trained on; every arm flies the same
suite scenes as the study's.

Arms (seed 0; BC `-long` runs 6000 steps instead of 3000, so its cosine rate decays half
as fast; `-constant` keeps the rate at 3e-4, as study v2's BC did):
  straight            the obstacle-blind line: the floor on these scenes
  shipped             the policy in models/, evaluated as it is
  bc-vel              the shipped kind of BC rebuilt: demos from `columns` + `cylinders`
  bc-forest-vel       the same BC on demos from `columns` + `forest`
  bc-vel-long         bc-vel, 6000 steps
  bc-forest-vel-long  bc-forest-vel, 6000 steps
  bc-long             bc-vel-long on velocity-free labels (study v3's BC, 6000 steps)
  bc-vel-constant     bc-vel at a constant rate (study v2's BC recipe)

    python -m experiments.probe_v7   # about 110 min on 2 cores; it resumes
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

from experiments.probes import probe_main
from experiments.results import (
    compute_spent,
    final_losses,
    minutes_line,
    probe_table,
    write_probe_docs,
)
from experiments.study import ROOT, SHIPPED, SUITES, Scale, collect_demos, evaluate, pretrain

SEED = 0
VELOCITY_GAIN = 0.5  # the shipped policy's labels
# arm -> (training family beside `columns`, the expert's velocity gain, BC steps, schedule)
CHAINS = {
    "bc-forest-vel": ("forest", VELOCITY_GAIN, 3000, "cosine"),
    "bc-vel": ("cylinders", VELOCITY_GAIN, 3000, "cosine"),
    "bc-vel-long": ("cylinders", VELOCITY_GAIN, 6000, "cosine"),
    "bc-forest-vel-long": ("forest", VELOCITY_GAIN, 6000, "cosine"),
    "bc-long": ("cylinders", 0.0, 6000, "cosine"),
    "bc-vel-constant": ("cylinders", VELOCITY_GAIN, 3000, "constant"),
}
ARMS = ("straight", "shipped", *CHAINS)


def run_probe(out: Path, s: Scale, workers: int) -> None:
    """The floor and the shipped policy, then each BC arm in `CHAINS`' order (the most
    telling first, so a stopped probe has them)."""
    w = ["--workers", str(workers)]
    evaluate(out, "straight", SEED, "straight", SUITES, s, workers)
    evaluate(out, "shipped", SEED, str(SHIPPED), SUITES, s, workers)
    for arm in CHAINS:
        bc, _ = build_bc(out, arm, s, w)
        evaluate(out, arm, SEED, str(bc), SUITES, s, workers)


def build_bc(out: Path, arm: str, s: Scale, w: list[str]) -> tuple[Path, Path]:
    """One `CHAINS` arm's demos and BC run (probe v8 starts DAgger from them)."""
    family, gain, steps, schedule = CHAINS[arm]
    # Velocity-free demos fly the same scenes under their own names.
    prefix = "demos" if gain else "demos-free"
    parts = (("columns", 0), (family, 0))
    labels = replace(s, velocity_gain=gain)
    demos = collect_demos(out, f"{prefix}-columns-{family}", parts, labels, w, prefix=prefix)
    recipe = replace(s, bc_steps=steps, bc_schedule=schedule)
    return pretrain(out, out / f"{arm}-s{SEED}", demos, recipe, SEED), demos


def write_probe(out: Path, docs: Path, s: Scale) -> Path:
    arms, table = probe_table(out, ARMS)
    lines = [
        "# Probe v7: what today's BC needs to fly like the shipped policy",
        "",
        "Written by `python -m experiments.probe_v7` from a real run on a 2-core CPU, seed "
        f"0, {s.eval_episodes} episodes per row (Wilson 95% interval). Each BC arm is the "
        "study's BC (100 + 100 DART flights, batches of 64 at 3e-4) with the changes its "
        "name says: `-vel` labels with the expert's velocity term (gain "
        f"{VELOCITY_GAIN}, as the shipped policy's), `forest` scenes in place of "
        "`cylinders`, `-long` 6000 steps in place of 3000, `-constant` no warm-up or decay. "
        "**Bold**: better than the obstacle-blind line on that row; *(≤ straight)*: not.",
        "",
        *table,
        "",
        "BC loss (MSE to the expert's label) at the last step: training batches, held-out "
        "demo episodes:",
        "",
    ]
    losses = final_losses(out, {arm: f"{arm}-s{SEED}" for arm in CHAINS})
    for arm, m in losses.items():
        lines.append(f"- {arm}: step {m['step']}, {m['train_loss']:.4f}, {m['val_loss']:.4f}")
    minutes = compute_spent(out)
    lines += ["", minutes_line(minutes, "Wall-clock minutes per kind of command")]
    data = {"arms": arms, "losses": losses, "minutes": minutes}
    return write_probe_docs(docs, "probe_v7", lines, data)


def main() -> None:
    probe_main(__doc__, run_probe, write_probe, ROOT / "out" / "probe-v7")


if __name__ == "__main__":
    main()
