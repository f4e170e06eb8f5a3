"""A study's records kept beside its docs, so it resumes on another machine: `out/` (the
runs, the datasets) is lost between sessions, but the docs are committed.

A unit is a set of evaluations and the runs whose metrics the tables read (DAgger's
learner flights, fine-tuning's curve). `keep` copies a unit into the store once all of
its evaluations have finished; `restore` copies every kept unit back into a fresh `out/`,
where the study skips the training of any unit whose evaluations are all there.

    STORE/eval/ARM-SEED/SUITE.json    out/eval/ARM-SEED/SUITE/results.json
    STORE/runs/RUN/metrics.jsonl      out/RUN/metrics.jsonl
    STORE/compute.jsonl               out/compute.jsonl
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

# (arm, seed, suites): one arm's evaluations on one seed.
Evals = tuple[tuple[str, int, tuple[str, ...]], ...]


def evaluated(out: Path, evals: Evals) -> bool:
    """Whether every evaluation in `evals` has its results in `out`."""
    return all(
        (out / "eval" / f"{arm}-{seed}" / suite / "results.json").exists()
        for arm, seed, suites in evals
        for suite in suites
    )


def keep(out: Path, store: Path, evals: Evals, runs: tuple[str, ...] = ()) -> bool:
    """Copy a finished unit (its evaluations' results, its `runs`' metrics) and the compute
    log into `store`; False, copying nothing, while an evaluation is missing."""
    if not evaluated(out, evals):
        return False
    for arm, seed, suites in evals:
        for suite in suites:
            _copy(out / "eval" / f"{arm}-{seed}" / suite / "results.json",
                  store / "eval" / f"{arm}-{seed}" / f"{suite}.json")  # fmt: skip
    for run in runs:
        if (out / run / "metrics.jsonl").exists():
            _copy(out / run / "metrics.jsonl", store / "runs" / run / "metrics.jsonl")
    if (out / "compute.jsonl").exists():  # as logged wherever each row ran
        rows = [json.loads(line) for line in (out / "compute.jsonl").read_text().splitlines()]
        store.mkdir(parents=True, exist_ok=True)
        (store / "compute.jsonl").write_text(
            "".join(
                json.dumps({k: v for k, v in r.items() if k != "restored"}) + "\n" for r in rows
            )
        )
    return True


def restore(store: Path, out: Path) -> int:
    """Copy the kept units into `out` where it lacks them; returns how many files came
    back. The compute log comes back only into an `out` that has none, each row marked
    `restored`: those rows still count as compute spent and keep their arguments (so the
    store, which `keep` rewrites without the mark, loses nothing), but `study.finished`
    does not take them for commands whose outputs are here."""
    n = 0
    for f in sorted((store / "eval").glob("*/*.json")):
        n += _copy_new(f, out / "eval" / f.parent.name / f.stem / "results.json")
    for f in sorted((store / "runs").glob("*/metrics.jsonl")):
        n += _copy_new(f, out / f.parent.name / "metrics.jsonl")
    log = store / "compute.jsonl"
    if log.exists() and not (out / "compute.jsonl").exists():
        rows = [json.loads(line) for line in log.read_text().splitlines()]
        out.mkdir(parents=True, exist_ok=True)
        (out / "compute.jsonl").write_text(
            "".join(json.dumps({**r, "restored": True}) + "\n" for r in rows)
        )
        n += 1
    return n


def _copy(src: Path, dst: Path) -> None:
    dst.parent.mkdir(parents=True, exist_ok=True)
    shutil.copyfile(src, dst)


def _copy_new(src: Path, dst: Path) -> int:
    if dst.exists():
        return 0
    _copy(src, dst)
    return 1
