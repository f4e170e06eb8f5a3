"""Probe v39 (issue 13): BC run to the end of its schedule. Study v6's BC runs were set
24000 steps on a cosine schedule, but they stopped early, at 10700-12600 steps, when the
validation MSE had not improved for 30 evaluations, and kept the best-validation weights:
the learning rate was still about half its peak. Probe v38 trained each run on for 8000
steps, annealed to zero and keeping the last weights, and it flew better although the
validation MSE hardly moved. So the validation MSE may be a poor stand-in for flying, and
the early stop the thing that costs. Here BC trains from scratch as study v6's did, one
thing changed: `--keep last`, so it runs all 24000 steps and keeps the last weights.

  bc-full   study v6's BC recipe (800 DART flights, 24000 steps of 64, cosine from 3e-4)
            with no early stop, the last step's weights kept

All fly the study's scenes (the first 20 per suite row), beside study v6's `bc` and probe
v38's `bc-more`. Decided before the run: running the schedule to its end is worth adopting
as BC's recipe if `bc-full` beats study v6's `bc` on the held-out mean of rows on at least
two of the three seeds and by at least 3 points pooled over them. Seeds run one by one; a
probe stopped part way says so and decides nothing. No held-out shape is trained on.

    python -m experiments.probe_v39   # about 65 min per seed in fp32

The demos are study v6's, under out/study-v6 (the same command, so they are found done
there; on a fresh machine they are collected again, about 15 min).
"""

from __future__ import annotations

import json
import tempfile
from pathlib import Path

from experiments import records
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
from experiments.study import ROOT, SUITES, Scale, collect_demos, demo_parts, evaluate, pretrain

ARM = "bc-full"
SEEDS = (0, 1, 2)
STUDY_OUT = ROOT / "out" / "study-v6"  # the study's demos
STUDY = ROOT / "docs" / "study-v6"  # its committed records: the arms compared against
MORE = ROOT / "docs" / "probe_v38.json"  # bc-more's held-out means, seed by seed
GAIN = 0.03  # pooled held-out mean that the full schedule must add, set before the run


def run_probe(out: Path, s: Scale, workers: int, seeds: tuple[int, ...] = SEEDS) -> None:
    demos = collect_demos(STUDY_OUT, "demos", demo_parts(s), s, ["--workers", str(workers)])
    for seed in seeds:  # seed by seed, so a stopped probe has whole seeds
        run = pretrain(out, out / f"{ARM}-s{seed}", demos, s, seed, "--keep", "last")
        evaluate(out, ARM, seed, str(run), SUITES, s, workers)


def write_probe(out: Path, docs: Path, s: Scale) -> Path:
    with tempfile.TemporaryDirectory() as tmp:
        records.restore(STUDY, Path(tmp))
        study = {a: episodes_by_seed(Path(tmp), a) for a in ("straight", "bc")}
    ours = episodes_by_seed(out, ARM)
    seeds = sorted(ours)
    arms = {"bc": study["bc"], ARM: ours}
    pooled = {"straight": pool(list(study["straight"].values()))} | pool_arms(arms, seeds)
    mean, table = seed_table(arms, seeds)
    more = json.loads(MORE.read_text())["heldout_by_seed"]["bc-more"] if MORE.exists() else {}
    lines = [
        "# Probe v39: BC run to the end of its schedule",
        "",
        "Written by `python -m experiments.probe_v39` from a real run on a 2-core CPU.",
        "",
        f"`{ARM}` is study v6's BC recipe (800 DART flights, {s.bc_steps} steps of 64, "
        f"{s.bc_schedule} from {s.bc_lr:g}) with no early stop: all {s.bc_steps} steps, the "
        "last step's weights. `bc` (early-stopped, the best validation weights) and "
        f"`straight` are study v6's, on the same scenes ({s.eval_episodes} per suite row), "
        f"pooled over seeds {', '.join(map(str, seeds))}. Success (Wilson 95% interval). "
        "**Bold**: better than the obstacle-blind line; *(≤ straight)*: not.",
        "",
        *pooled_table(pooled),
        "",
        "Held-out mean of rows, seed by seed (`bc-more`: probe v38's, `bc` trained on for "
        "8000 steps):",
        "",
        *with_column(table, "bc-more", more, seeds),
    ]
    data: dict = {"pooled": pooled, "heldout_by_seed": mean, "gain_at": GAIN}
    verdict = seed_verdict(mean, pooled, ARM, "bc", seeds, SEEDS, GAIN)
    if verdict is not None:
        data |= verdict
        lines += ["", rule_line(verdict, ARM, "study v6's `bc`", seeds, SEEDS, GAIN,
                                "the full schedule",
                                yes="is worth adopting as BC's recipe.")]  # fmt: skip
    with_minutes(out, lines, data)
    return write_probe_docs(docs, "probe_v39", lines, data)


def main() -> None:
    probe_main(__doc__, run_probe, write_probe, ROOT / "out" / "probe-v39", SEEDS, scale="v6")


if __name__ == "__main__":
    main()
