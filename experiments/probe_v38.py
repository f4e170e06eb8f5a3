"""Probe v38 (issue 13): training on. Probe v37's seed-0 control found that study v6's BC
run, trained 8000 more steps on its own 800 demo flights, flew 85% on the held-out mean of
rows against 79% before, as much as 800 new flights bought it (84%). That is one seed,
and the one whose `bc` was the weakest of three. Here the same continuation runs on seeds
1 and 2, and seed 0's run (probe v37's, the same command) is flown again beside them.

  bc-more   study v6's `bc-sK`, then 8000 more BC steps (cosine from 2e-4, the last
            step's weights kept) on the same 800 flights

All fly the study's scenes (the first 20 per suite row), beside study v6's `bc` and
`dagger` (their runs as they are) and probe v37's `bc2x` (the same steps on 1600 flights,
seed by seed from docs/probe_v37.json). Decided before seeds 1 and 2 ran, knowing seed 0:
training on is worth adopting as BC's recipe if `bc-more` beats study v6's `bc` on the
held-out mean of rows on at least two of the three seeds and by at least 3 points pooled
over them. The shipped policy stays what it is: a recipe is adopted by a study, not a
probe. No held-out shape is trained on.

    python -m experiments.probe_v38   # about 25 min per seed

The BC runs and demos are study v6's, under out/study-v6, and the `bc-more` runs are
probe v37's, under out/probe-v37 (the same commands, so they are found done there; on a
fresh machine they are trained again, about 45 min per seed).
"""

from __future__ import annotations

import json
import tempfile
from pathlib import Path

from experiments import records
from experiments.probe_v37 import CONTROL, LR, STEPS, more_bc
from experiments.probes import probe_main
from experiments.results import (
    episodes_by_seed,
    pool,
    pool_arms,
    pooled_table,
    rule_line,
    seed_table,
    seed_verdict,
    with_column,
    with_minutes,
    write_probe_docs,
)
from experiments.study import ROOT, Scale, collect_demos, demo_parts, pretrain

ARM = CONTROL
SEEDS = (0, 1, 2)
STUDY_OUT = ROOT / "out" / "study-v6"  # the study's BC runs and demos
RUNS = ROOT / "out" / "probe-v37"  # where probe v37 trained seed 0's `bc-more`
STUDY = ROOT / "docs" / "study-v6"  # its committed records: the arms compared against
TWICE = ROOT / "docs" / "probe_v37.json"  # bc2x's held-out means, seed by seed
GAIN = 0.03  # pooled held-out mean that training on must add, set before the run


def run_probe(out: Path, s: Scale, workers: int, seeds: tuple[int, ...] = SEEDS) -> None:
    demos = collect_demos(STUDY_OUT, "demos", demo_parts(s), s, ["--workers", str(workers)])
    for seed in seeds:  # seed by seed, so a stopped probe has whole seeds
        bc = pretrain(STUDY_OUT, STUDY_OUT / f"bc-s{seed}", demos, s, seed)
        more_bc(out, ARM, bc, demos, s, seed, workers, runs=RUNS)


def write_probe(out: Path, docs: Path, s: Scale) -> Path:
    with tempfile.TemporaryDirectory() as tmp:
        records.restore(STUDY, Path(tmp))
        study = {a: episodes_by_seed(Path(tmp), a) for a in ("straight", "bc", "dagger")}
    ours = episodes_by_seed(out, ARM)
    seeds = sorted(ours)
    arms = {"bc": study["bc"], "dagger": study["dagger"], ARM: ours}
    pooled = {"straight": pool(list(study["straight"].values()))} | pool_arms(arms, seeds)
    mean, table = seed_table(arms, seeds)
    twice = json.loads(TWICE.read_text())["heldout_by_seed"]["bc2x"]
    lines = [
        "# Probe v38: training on",
        "",
        "Written by `python -m experiments.probe_v38` from a real run on a 2-core CPU.",
        "",
        f"`{ARM}` is study v6's BC run on each seed (800 DART flights) trained on for "
        f"{STEPS} more steps of 64 (cosine from {LR:g}, the last step's weights) on the "
        "same 800 flights. `bc`, `dagger` and `straight` are study v6's, on the same "
        f"scenes ({s.eval_episodes} per suite row), pooled over seeds "
        f"{', '.join(map(str, seeds))}. Success (Wilson 95% interval). **Bold**: better "
        "than the obstacle-blind line; *(≤ straight)*: not.",
        "",
        *pooled_table(pooled),
        "",
        "Held-out mean of rows, seed by seed (`bc2x`: probe v37's, the same steps on 1600 "
        "flights):",
        "",
        *with_column(table, "bc2x", twice, seeds),
    ]
    data: dict = {"pooled": pooled, "heldout_by_seed": mean, "gain_at": GAIN}
    verdict = seed_verdict(mean, pooled, ARM, "bc", seeds, SEEDS, GAIN)
    if verdict is not None:
        data |= verdict
        lines += ["", rule_line(verdict, ARM, "study v6's `bc`", seeds, SEEDS, GAIN,
                                "training on", when="seeds 1 and 2 ran",
                                yes="is worth adopting as BC's recipe.")]  # fmt: skip
    with_minutes(out, lines, data)
    return write_probe_docs(docs, "probe_v38", lines, data)


def main() -> None:
    probe_main(__doc__, run_probe, write_probe, ROOT / "out" / "probe-v38", SEEDS, scale="v6")


if __name__ == "__main__":
    main()
