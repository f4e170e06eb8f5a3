"""Probe v34 (issue 13): four times the demos at the same epochs. The issue names too little
data and training as a cause (we had 12.5k frames, the anchors 90-110k frames at 100-150
epochs). Two halves of that were probed apart: probe v10's `bc-taut-x4` took 4x the
flights at the same 6000 steps (a quarter of the epochs) and flew 58% held-out; probe v13
took the shipped demos at twice the steps and flew 67% against 69% (its validation loss
had stopped falling). Here both move together, on seed 0:

  bc-wide-x4   the shipped policy's BC recipe (velocity-free labels from the 0.35 m expert,
               DART noise 0.15, cosine rate from 3e-4, batches of 64) on 400 `columns` +
               400 `cylinders` flights (collect seeds 0-3 of 100 each; seed 0 is the
               shipped demos) at 24000 steps: about the shipped BC's 24 epochs

Rule, set before the run: the lever counts if bc-wide-x4 flies >= 75% held-out (mean of
rows), above every BC on the 200 shipped flights so far (52-69%) and probe v15's 300
(72%, 71%). The references are study v5's `bc` and `dagger` arms on the same suite scenes
(its records under docs/study-v5). No held-out shape is trained on.

    python -m experiments.probe_v34   # about 90 min on 2 cores; it resumes
"""

from __future__ import annotations

import tempfile
from dataclasses import replace
from pathlib import Path

from experiments import probe_v10, records
from experiments.probe_v7 import SEED
from experiments.probe_v13 import val_losses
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
from experiments.study import ROOT, SUITES, Scale, collect_demos, evaluate
from experiments.study import pretrain as run_pretrain

ARM, PARTS, STEPS = "bc-wide-x4", 4, 24000
RULE = 0.75  # held-out mean of rows that would make data + epochs the lever
STUDY = ROOT / "docs" / "study-v5"  # study v5's committed records: its bc and dagger arms


def run_probe(out: Path, s: Scale, workers: int) -> None:
    w = ["--workers", str(workers)]
    labels = replace(s, velocity_gain=0.0, expert_margin=probe_v10.WIDE)
    parts = tuple((f, k) for f in probe_v10.FAMILIES for k in range(PARTS))
    demos = collect_demos(out, "demos-wide-x4", parts, labels, w, prefix="demos-wide")
    evaluate(out, "straight", SEED, "straight", SUITES, s, workers)
    bc = run_pretrain(out, out / f"{ARM}-s{SEED}", demos, replace(labels, bc_steps=steps(s)), SEED)
    evaluate(out, ARM, SEED, str(bc), SUITES, s, workers)


def steps(s: Scale) -> int:
    """24000 at full scale; the smoke scale keeps its own tiny count."""
    return STEPS if s.bc_steps == Scale.bc_steps else s.bc_steps


def frames(demos: Path) -> int | None:
    info = demos / "meta" / "info.json"
    return read_json(info).get("total_frames") if info.exists() else None


def write_probe(out: Path, docs: Path, s: Scale) -> Path:
    arms, table = probe_table(out, ("straight", ARM))
    held = heldout_by_seed(out, ARM).get(SEED)
    with tempfile.TemporaryDirectory() as tmp:  # the store's layout is not eval's
        records.restore(STUDY, Path(tmp))
        study = {a: heldout_by_seed(Path(tmp), a) for a in ("bc", "dagger")}
    v10, v15 = read_json(docs / "probe_v10.json"), read_json(docs / "probe_v15.json")
    n = frames(out / "demos-wide-x4")
    lines = [
        "# Probe v34: four times the demos at the same epochs",
        "",
        "Written by `python -m experiments.probe_v34` from a real run on a 2-core CPU.",
        "",
        f"`{ARM}` is the shipped policy's BC recipe (velocity-free labels from the "
        f"{probe_v10.WIDE} m expert, DART noise {s.noise}, cosine rate from {s.bc_lr}, "
        f"batches of 64, BC seed {SEED}) on {PARTS * s.demos_per_family} `columns` + "
        f"{PARTS * s.demos_per_family} `cylinders` flights ({n} frames) at {steps(s)} steps. "
        f"Success, {s.eval_episodes} episodes per row (Wilson 95% interval). **Bold**: "
        "better than the obstacle-blind line on that row; *(≤ straight)*: not.",
        "",
        *table,
        "",
        "Held-out mean of rows on the same suite scenes, for reference:",
        "",
    ]
    what = {"bc": "200 flights, 6000 steps", "dagger": "that BC + one DAgger round"}
    for arm, by_seed in study.items():
        cells = ", ".join(f"seed {k} {100 * x:.0f}%" for k, x in sorted(by_seed.items()))
        lines.append(f"- study v5 `{arm}` ({what[arm]}): {cells}")
    for name, ref, what in (
        (probe_v10.WIDE_ARM, v10.get("wide_by_seed", {}), "probe v10, 200 flights, 6000 steps"),
        ("bc-wide-forest", v15.get("heldout_by_seed", {}).get("bc-wide-forest", {}),
         "probe v15, 300 flights, 6000 steps"),
    ):  # fmt: skip
        cells = ", ".join(f"seed {k} {100 * x:.0f}%" for k, x in sorted(ref.items()))
        lines.append(f"- `{name}` ({what}): {cells}")
    if held is not None:
        verdict = "passes" if held >= RULE else "misses"
        lines += ["", f"`{ARM}` seed {SEED}: {100 * held:.0f}% held-out; it {verdict} the "
                  f"{100 * RULE:.0f}% set before the run."]  # fmt: skip
    loss = val_losses(out / f"{ARM}-s{SEED}")
    if loss:
        m = loss
        lines += ["", f"Demo validation loss (MSE on held-back demo episodes; BC keeps the "
                  f"best weights): best {m['best_val_loss']:.4f} at step {m['best_step']} "
                  f"(training loss {m['train_loss_at_best']:.4f}; ran to step "
                  f"{m['last_step']} in {m['minutes']:g} min). The shipped demos' 6000-step "
                  "BC: 0.0064 (probe v10)."]  # fmt: skip
    lines += ["", "Failed flights that left the flight volume rather than hit an obstacle:", ""]
    lines += [f"- {a}: {left_bounds_line(p)}" for a, p in arms.items() if a != "straight"]
    minutes = compute_spent(out)
    lines += ["", minutes_line(minutes, "Wall-clock minutes per kind of command")]
    data = {"arms": arms, "frames": n, "heldout": held, "rule": RULE,
            "losses": {ARM: loss} if loss else {}, "minutes": minutes}  # fmt: skip
    return write_probe_docs(docs, "probe_v34", lines, data)


def main() -> None:
    probe_main(__doc__, run_probe, write_probe, ROOT / "out" / "probe-v34")


if __name__ == "__main__":
    main()
