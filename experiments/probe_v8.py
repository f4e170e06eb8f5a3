"""Probe v8 (issue 13): does DAgger lift a BC that is fully trained? Every study v3 arm
started DAgger from a 3000-step cosine BC that probe v7 found under-trained (22-24% held
out; at 6000 steps 64-70%). Here study v3's DAgger rounds, unchanged, start from probe v7's
6000-step BC runs, and the study's fine-tune follows the velocity-free chain. No held-out
shape is trained on; every arm flies the same suite scenes as the study's.

Arms (seed 0):
  straight         the obstacle-blind line: the floor on these scenes
  shipped          the policy in models/, evaluated as it is
  bc-long          probe v7's velocity-free BC, 6000 steps (study v3's labels)
  dagger-long      bc-long, then study v3's three DAgger rounds on new `cylinders` scenes
                   (not probe v5's `dagger-long`, which trained a DAgger run longer)
  ours-long        dagger-long -> critic warm-start -> the study's DDPG fine-tune
  dagger-long-itN  dagger-long after round 1 and 2 (held-out only): the curve
  bc-vel-long      probe v7's BC on labels with the expert's velocity term, 6000 steps
  dagger-vel-long  bc-vel-long, then the same rounds, relabelling with the velocity term

It shares probe v7's run directory: the BC runs there are skipped as finished, and missing
ones are trained first (about 40 min more).

    python -m experiments.probe_v8   # about 100 min on 2 cores after probe v7; it resumes
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

from experiments.probe_v7 import CHAINS, SEED, build_bc
from experiments.probes import probe_main
from experiments.results import (
    compute_spent,
    curve_lines,
    dagger_curve,
    flight_rates,
    learner_success,
    minutes_line,
    probe_table,
    write_probe_docs,
)
from experiments.study import (
    ROOT,
    SHIPPED,
    SUITES,
    Scale,
    dagger_rounds,
    evaluate,
    fine_tune,
)
from toolkit.agents.checkpoint import read_metrics

# DAgger arm -> the probe v7 BC it starts from; the labels' velocity gain follows the BC's.
STARTS = {"dagger-long": "bc-long", "dagger-vel-long": "bc-vel-long"}
ARMS = ("straight", "shipped", "bc-long", "dagger-long", "ours-long", "bc-vel-long",
        "dagger-vel-long")  # fmt: skip
FINE_TUNED = "dagger-long"


def run_probe(out: Path, s: Scale, workers: int) -> None:
    """The floor, the shipped policy, then each chain, the study's labels first with its
    fine-tune and round curve, so a stopped probe has the study's whole chain."""
    w = ["--workers", str(workers)]
    evaluate(out, "straight", SEED, "straight", SUITES, s, workers)
    evaluate(out, "shipped", SEED, str(SHIPPED), SUITES, s, workers)
    for arm, start in STARTS.items():
        bc, demos = build_bc(out, start, s, w)
        evaluate(out, start, SEED, str(bc), SUITES, s, workers)
        labels = replace(s, velocity_gain=CHAINS[start][1])
        dagger = dagger_rounds(out, bc, demos, labels, SEED, w, name=arm)
        evaluate(out, arm, SEED, str(dagger), SUITES, s, workers)
        if arm != FINE_TUNED:
            continue
        ours = fine_tune(out, dagger, demos, s, SEED, prefix="long-")
        evaluate(out, "ours-long", SEED, str(ours), SUITES, s, workers)
        for r, n in enumerate(s.round_ends()[:-1], start=1):
            run = str(out / f"{arm}-s{SEED}-r{r}")
            evaluate(out, f"{arm}-it{n}", SEED, run, ("heldout",), s, workers)


def owns(row: dict) -> bool:
    """Whether a row of the shared compute.jsonl is this probe's, not probe v7's."""
    text = " ".join([str(row.get("out") or ""), *row.get("args", ())])
    return any(f"/{name}" in text for name in (*STARTS, "long-warmstart", "long-ours", "ours-long"))


def write_probe(out: Path, docs: Path, s: Scale) -> Path:
    arms, table = probe_table(out, ARMS)
    lines = [
        "# Probe v8: DAgger from a fully trained BC",
        "",
        "Written by `python -m experiments.probe_v8` from a real run on a 2-core CPU, seed "
        f"0, {s.eval_episodes} episodes per row (Wilson 95% interval). The BC arms are probe "
        "v7's 6000-step runs (velocity-free labels, and `-vel` with the expert's velocity "
        "term); each `dagger-` arm runs study v3's DAgger rounds unchanged from one of them "
        f"({len(s.rounds)} rounds, {s.round_ends()[-1]} iterations of {s.dagger_episodes} "
        "learner flights on new `cylinders` scenes, fallback radius growing from 0). "
        "`ours-long` is the study's warm-start and fine-tune from `dagger-long`. **Bold**: "
        "better than the obstacle-blind line on that row; *(≤ straight)*: not.",
        "",
        *table,
    ]
    curve = dagger_curve(out, s.round_ends(), STARTS[FINE_TUNED], FINE_TUNED)
    lines += ["", f"{FINE_TUNED}'s held-out mean of rows after each DAgger round (0: its BC):", ""]
    lines += curve_lines(curve)
    flights = {a: learner_success(out, a, SEED, len(s.rounds)) for a in STARTS}
    lines += ["", "Learner-flight success on new training scenes, per DAgger iteration:", ""]
    lines += [f"- {arm}: {flight_rates(rounds)}" for arm, rounds in flights.items()]
    dip = [(m["step"], m["eval_success"]) for m in read_metrics(out / f"long-ours-s{SEED}")
           if "eval_success" in m]  # fmt: skip
    if dip:
        lines += ["", "ours-long's held-out `boxes` success during fine-tuning (env step, "
                  "rate): " + ", ".join(f"{k} {100 * v:.0f}%" for k, v in dip)]  # fmt: skip
    minutes = compute_spent(out, owns)
    lines += ["", minutes_line(minutes, "Wall-clock minutes of this probe's own commands")]
    data = {"arms": arms, "curve": curve, "learner_success": flights, "fine_tune": dip,
            "minutes": minutes}  # fmt: skip
    return write_probe_docs(docs, "probe_v8", lines, data)


def main() -> None:
    probe_main(__doc__, run_probe, write_probe, ROOT / "out" / "probe-v7")


if __name__ == "__main__":
    main()
