"""Probe v6 (issue 13): is the held-out gap the training distribution? On seed 0, study v3's
chain is run again with one thing changed: every `cylinders` scene it trains on becomes a
`forest` scene, cylinders of the same kinds at a density and size scale that each scene
draws for itself (0.5-2.5x and 0.6-1.8x). As many demo flights, DAgger flights and updates;
no held-out shape is trained on. Every arm flies the same suite scenes as the study's.

Arms (seed 0; `--seeds 0 1` runs the forest arms on seed 1 too):
  straight       the obstacle-blind line: the floor on these scenes
  bc             study v3's BC (demos from `columns` + `cylinders`)
  dagger         study v3's chain: bc, then three DAgger rounds on new `cylinders` scenes
  bc-forest      BC on demos from `columns` + `forest`
  dagger-forest  bc-forest, then the same three DAgger rounds on new `forest` scenes

It shares probe v5's run directory, whose `bc` and `dagger` runs are study v3's seed-0 chain
rebuilt: what is there is skipped as finished, and what is missing is run first.

    python -m experiments.probe_v6   # about 55 min on 2 cores after probe v5; it resumes
    python -m experiments.probe_v6 --seeds 0 1   # then about 50 min more
"""

from __future__ import annotations

from pathlib import Path

from experiments.probes import probe_main
from experiments.results import (
    compute_spent,
    flight_rates,
    heldout_by_seed,
    learner_success,
    minutes_line,
    probe_table,
    write_probe_docs,
)
from experiments.study import (
    ROOT,
    SUITES,
    Scale,
    collect_demos,
    dagger_rounds,
    evaluate,
    pretrain,
)

SEED = 0
ARMS = ("straight", "bc", "dagger", "bc-forest", "dagger-forest")
WIDE = "forest"


def run_probe(out: Path, s: Scale, workers: int, seeds: tuple[int, ...] = (SEED,)) -> None:
    """The wide chain on each seed, then the study's chain on seed 0 (on other seeds, study
    v3's recorded results are the baseline)."""
    w = ["--workers", str(workers)]
    evaluate(out, "straight", SEED, "straight", SUITES, s, workers)
    chains = [(f"-{WIDE}", WIDE, f"demos-columns-{WIDE}", seed) for seed in seeds]
    for arm, family, merged, seed in (*chains, ("", "cylinders", "demos", SEED)):
        demos = collect_demos(out, merged, (("columns", 0), (family, 0)), s, w)
        bc = pretrain(out, out / f"bc{arm}-s{seed}", demos, s, seed)
        evaluate(out, f"bc{arm}", seed, str(bc), SUITES, s, workers)
        dagger = dagger_rounds(out, bc, demos, s, seed, w, name=f"dagger{arm}", family=family)
        evaluate(out, f"dagger{arm}", seed, str(dagger), SUITES, s, workers)


def owns(row: dict) -> bool:
    """Whether a row of the shared compute.jsonl is this probe's, not probe v5's."""
    text = " ".join([str(row.get("out") or ""), *row.get("args", ())])
    return f"-{WIDE}" in text or "/eval/bc-0/" in text


def write_probe(out: Path, docs: Path, s: Scale) -> Path:
    arms, table = probe_table(out, ARMS)
    lines = [
        "# Probe v6: a wider training distribution",
        "",
        "Written by `python -m experiments.probe_v6` from a real run on a 2-core CPU, "
        f"{s.eval_episodes} episodes per row and seed (Wilson 95% interval, pooled over the "
        "seeds that ran). `bc` and `dagger` are study v3's seed-0 chain (rebuilt by probe "
        "v5; on other seeds the baseline is study v3's recorded result). The `-forest` arms "
        "run the same commands with every `cylinders` scene replaced by a `forest` scene: "
        "cylinders of the same kinds at a density and size scale drawn per scene. **Bold**: "
        "better than the obstacle-blind line on that row; *(≤ straight)*: not.",
        "",
        *table,
    ]
    per_seed = {a: heldout_by_seed(out, a) for a in arms}
    lines += ["", "Held-out mean of rows, seed by seed:", ""]
    lines += [
        f"- {a}: " + ", ".join(f"seed {k} {100 * x:.0f}%" for k, x in v.items())
        for a, v in per_seed.items()
    ]
    flights = {
        f"{n}, seed {k}": learner_success(out, n, k, len(s.rounds))
        for n in ("dagger", f"dagger-{WIDE}")
        for k in per_seed.get(n, {})
    }
    lines += ["", "Learner-flight success on new training scenes, per DAgger iteration:", ""]
    lines += [f"- {name}: {flight_rates(rounds)}" for name, rounds in flights.items()]
    minutes = compute_spent(out, owns)
    lines += ["", minutes_line(minutes, "Wall-clock minutes of this probe's own commands")]
    data = {"arms": arms, "per_seed": per_seed, "learner_success": flights, "minutes": minutes}
    return write_probe_docs(docs, "probe_v6", lines, data)


def main() -> None:
    probe_main(__doc__, run_probe, write_probe, ROOT / "out" / "probe-v5", seeds=(SEED,))


if __name__ == "__main__":
    main()
