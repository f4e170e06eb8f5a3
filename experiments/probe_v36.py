"""Probe v36 (issue 13): DAgger on fenced rollouts. Study v6's `fenced` arm flies each
seed's DAgger policy inside `toolkit fence`, but that policy's learner flights flew
unfenced, so some of the states it was relabelled on lie past the fence, where the fenced
policy never goes. Here study v6's DAgger round runs again from the same BC on each seed,
one thing changed: the learner flies inside `toolkit fence`'s defaults (`toolkit dagger
--fenced-rollouts`).

  dagger-fr         that round, evaluated as it is (beside study v6's `dagger`)
  dagger-fr-fenced  that round inside `toolkit fence` (beside study v6's `fenced`)

Both fly the study's scenes (the first 20 per suite row). Decided before the run: fenced
rollouts are worth adopting if `dagger-fr-fenced` beats study v6's `fenced` on the
held-out mean of rows on at least two of the three seeds and by at least 3 points pooled
over them. No held-out shape is trained on.

    python -m experiments.probe_v36   # study v6's scale; about 20 min per seed on 2 cores

The BC runs and demos are study v6's, under out/study-v6 (the same commands, so they are
found done there; on a fresh machine they are trained again, about 45 min per seed).
"""

from __future__ import annotations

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
    with_minutes,
    write_probe_docs,
)
from experiments.study import (
    ROOT,
    SUITES,
    Scale,
    collect_demos,
    dagger_rounds,
    demo_parts,
    evaluate,
    pretrain,
)
from toolkit.agents.ensemble import make_fenced

ARM, FENCED = "dagger-fr", "dagger-fr-fenced"
SEEDS = (0, 1, 2)
STUDY_OUT = ROOT / "out" / "study-v6"  # the study's BC runs and demos
STUDY = ROOT / "docs" / "study-v6"  # its committed records: the arms compared against
GAIN = 0.03  # pooled held-out mean that fenced rollouts must add, set before the run


def run_probe(out: Path, s: Scale, workers: int, seeds: tuple[int, ...] = SEEDS) -> None:
    if s.fence is None:
        raise SystemExit("probe v36 compares fenced arms: pick a scale with a fence (v5, v6)")
    w = ["--workers", str(workers)]
    demos = collect_demos(STUDY_OUT, "demos", demo_parts(s), s, w)
    for seed in seeds:  # seed by seed, so a stopped probe has whole seeds
        bc = pretrain(STUDY_OUT, STUDY_OUT / f"bc-s{seed}", demos, s, seed)
        run = dagger_rounds(out, bc, demos, s, seed, w, name=ARM, extra=("--fenced-rollouts",))
        evaluate(out, ARM, seed, str(run), SUITES, s, workers)
        fenced = out / f"{ARM}-s{seed}-fenced"
        if not (fenced / "config.json").exists():
            make_fenced(run, fenced, *s.fence)
        evaluate(out, FENCED, seed, str(fenced), SUITES, s, workers)


def write_probe(out: Path, docs: Path, s: Scale) -> Path:
    with tempfile.TemporaryDirectory() as tmp:
        records.restore(STUDY, Path(tmp))
        study = {a: episodes_by_seed(Path(tmp), a) for a in ("straight", "dagger", "fenced")}
    ours = {a: episodes_by_seed(out, a) for a in (ARM, FENCED)}
    seeds = sorted(ours[FENCED])
    arms = {"dagger": study["dagger"], ARM: ours[ARM], "fenced": study["fenced"],
            FENCED: ours[FENCED]}  # fmt: skip
    pooled = {"straight": pool(list(study["straight"].values()))}
    pooled |= pool_arms(arms, seeds)
    lines = [
        "# Probe v36: DAgger on fenced rollouts",
        "",
        "Written by `python -m experiments.probe_v36` from a real run on a 2-core CPU.",
        "",
        f"`{ARM}` is study v6's DAgger round (2 iterations of {s.dagger_episodes} learner "
        "flights on `cylinders`, +1 m fallback radius per iteration) from the same BC run on "
        "each seed, with one change: the learner flies inside `toolkit fence`'s defaults "
        f"(`--fenced-rollouts`). `{FENCED}` is that round inside `toolkit fence` at the "
        "defaults. `dagger`, `fenced` and `straight` are study v6's, on the same scenes "
        f"({s.eval_episodes} per suite row), pooled over seeds {', '.join(map(str, seeds))}. "
        "Success (Wilson 95% interval). **Bold**: better than the obstacle-blind line; "
        "*(≤ straight)*: not.",
        "",
        *pooled_table(pooled),
        "",
        "Held-out mean of rows, seed by seed:",
        "",
    ]
    mean, table = seed_table(arms, seeds)
    lines += table
    data: dict = {"pooled": pooled, "heldout_by_seed": mean, "gain_at": GAIN}
    verdict = seed_verdict(mean, pooled, FENCED, "fenced", seeds, SEEDS, GAIN)
    if verdict is not None:
        data |= verdict
        lines += ["", rule_line(verdict, FENCED, "study v6's `fenced`", seeds, SEEDS, GAIN,
                                "fenced rollouts", yes="are worth adopting.",
                                no="are not adopted.")]  # fmt: skip
    with_minutes(out, lines, data)
    return write_probe_docs(docs, "probe_v36", lines, data)


def main() -> None:
    probe_main(__doc__, run_probe, write_probe, ROOT / "out" / "probe-v36", SEEDS, scale="v6")


if __name__ == "__main__":
    main()
