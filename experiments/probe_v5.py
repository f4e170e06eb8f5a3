"""Probe v5 (issue 13): is the dagger arm held back by too few DAgger flights or by too few
updates? On seed 0, study v3's chain is rebuilt with the same commands, then extended one
way at a time. Both extensions add the same 6000 updates; only `dagger-more` adds flights.
Every arm flies the same suite scenes as the study's.

Arms (seed 0):
  straight     the obstacle-blind line: the floor on these scenes
  dagger       study v3's seed-0 chain, rebuilt: BC, then three DAgger rounds (6 iterations)
  dagger-long  dagger's weights retrained on dagger's own aggregate, 6000 more updates
  dagger-more  dagger, then two more rounds like the last (4 iterations, 1500 updates each,
               120 more learner flights on new scenes); -half: after the first of them,
               held-out suite only

    python -m experiments.probe_v5   # about 90 min on 2 cores; resumes where it stopped
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

from experiments import probe_v6
from experiments.probes import probe_main
from experiments.results import (
    compute_spent,
    learner_success,
    minutes_line,
    probe_table,
    write_probe_docs,
)
from experiments.study import (
    ROOT,
    SUITES,
    Round,
    Scale,
    collect_demos,
    dagger_rounds,
    evaluate,
    pretrain,
    toolkit,
)
from toolkit.agents.checkpoint import read_metrics

SEED = 0
ARMS = ("straight", "dagger", "dagger-long", "dagger-more-half", "dagger-more")


def more_rounds(s: Scale) -> tuple[Round, ...]:
    """dagger-more's extra rounds: two more like the study's last."""
    return (s.rounds[-1],) * 2


def extra_updates(s: Scale) -> int:
    """dagger-long's updates: as many as dagger-more adds."""
    return sum(r.iterations * r.steps for r in more_rounds(s))


def run_probe(out: Path, s: Scale, workers: int) -> None:
    w = ["--workers", str(workers)]
    demos = collect_demos(out, "demos", (("columns", 0), ("cylinders", 0)), s, w)
    evaluate(out, "straight", SEED, "straight", SUITES, s, workers)
    bc = pretrain(out, out / f"bc-s{SEED}", demos, s, SEED)
    dagger = dagger_rounds(out, bc, demos, s, SEED, w)
    evaluate(out, "dagger", SEED, str(dagger), SUITES, s, workers)
    # More updates on the same data: dagger's last retrain, continued.
    aggregate = dagger / f"iter-{s.rounds[-1].iterations}" / "aggregate"
    long = out / f"dagger-long-s{SEED}"
    toolkit(out, "pretrain", "--init", str(dagger), "--dataset", str(aggregate),
            "--out", str(long), "--steps", str(extra_updates(s)), "--lr", str(s.dagger_lr),
            "--schedule", "cosine", "--keep", "last", "--seed", str(SEED))  # fmt: skip
    evaluate(out, "dagger-long", SEED, str(long), SUITES, s, workers)
    # More flights and as many updates: the study's rounds 1-3 are done, so this runs 4-5.
    more = dagger_rounds(out, bc, demos, replace(s, rounds=s.rounds + more_rounds(s)), SEED, w)
    half = str(out / f"dagger-s{SEED}-r{len(s.rounds) + 1}")
    evaluate(out, "dagger-more-half", SEED, half, ("heldout",), s, workers)
    evaluate(out, "dagger-more", SEED, str(more), SUITES, s, workers)


def write_probe(out: Path, docs: Path, s: Scale) -> Path:
    more, updates = more_rounds(s), extra_updates(s)
    arms, table = probe_table(out, ARMS)
    lines = [
        "# Probe v5: more DAgger flights, or more updates?",
        "",
        "Written by `python -m experiments.probe_v5` from a real run on a 2-core CPU, seed "
        f"{SEED}, {s.eval_episodes} episodes per row (Wilson 95% interval). `dagger` is study "
        "v3's seed-0 chain rebuilt with the same commands. `dagger-long` retrains its weights "
        f"on its own aggregate for {updates} more updates; `dagger-more` flies "
        f"{len(more)} more rounds like the last ({sum(r.iterations for r in more)} "
        f"iterations, {s.dagger_episodes} flights each, the same {updates} updates in "
        "all). **Bold**: better than the obstacle-blind line on that row; *(≤ straight)*: not.",
        "",
        *table,
    ]
    flights = learner_success(out, "dagger", SEED, len(s.rounds) + len(more))
    lines += [
        "",
        "Learner-flight success on new `cylinders` training scenes, per DAgger iteration, "
        "round by round (the expert takes over beyond the fallback radius):",
        "",
        *(f"- round {k}: " + ", ".join(f"{100 * x:.0f}%" for x in v) for k, v in flights.items()),
    ]
    losses = [m for m in read_metrics(out / f"dagger-long-s{SEED}") if "val_loss" in m]
    if losses:
        first, last = losses[0], losses[-1]
        lines += [
            "",
            f"dagger-long's BC loss (MSE to the expert's label) from step {first['step']} to "
            f"{last['step']}: training batches {first['train_loss']:.4f} -> "
            f"{last['train_loss']:.4f}, held-out episodes of the aggregate "
            f"{first['val_loss']:.4f} -> {last['val_loss']:.4f}.",
        ]
    minutes = compute_spent(out, lambda row: not probe_v6.owns(row))  # they share `out`
    lines += ["", minutes_line(minutes, "Wall-clock minutes per kind of command")]
    data = {"arms": arms, "learner_success": flights, "long_losses": losses, "minutes": minutes}
    return write_probe_docs(docs, "probe_v5", lines, data)


def main() -> None:
    probe_main(__doc__, run_probe, write_probe, ROOT / "out" / "probe-v5")


if __name__ == "__main__":
    main()
