"""Probe v44 (issue 13): does bf16 training fly as well as fp32? `toolkit pretrain
--precision auto` trains under bf16 autocast on a CPU with AVX512-BF16 or AMX, and every
policy of study v6 and probes v37-v43 was trained in fp32, on machines without them. This
machine has AVX512-BF16, so a user here gets bf16 by default. On seeds 0-2:

  bc-bf16  study v6's BC recipe (24000 steps of 64, cosine from 3e-4, validation early
           stop), then `bc-more`'s 8000 steps (cosine from 2e-4, the last step's weights),
           both with `--precision bf16`, on study v6's 800 flights (the same collect
           seeds, so the same flights; `experiments.machine_check` checks that this CPU
           flies study v6's scenes as its machines did)

against probe v40's `bc-more`, the same recipe in fp32 (probe v37's runs). Both fly the
first 60 scenes of every suite row: `(seen)` pools the first 20, `(fresh)` the other 40.
Beside it, in one run on this machine: `toolkit pretrain`'s samples per second in fp32
and in bf16, 400 steps each, alternated twice, medians of the logged windows (each with
pretrain's fp32 validation pass).

Decided before the run, on the fresh scenes: bf16 is as good as fp32 for `auto` to keep
picking it if `bc-bf16`'s fresh held-out mean, averaged over the seeds that ran, is at most
2 points below `bc-more`'s on the same seeds, and no seed is more than 5 points below its
fp32 twin. Otherwise `auto` should train in fp32. No held-out shape is trained on.

    python -m experiments.probe_v44   # about 25 min of demos, then about 35 min per seed
"""

from __future__ import annotations

import statistics
from dataclasses import replace
from pathlib import Path

from experiments import probe_v19, probe_v28, probe_v40
from experiments.probe_v37 import LR, STEPS
from experiments.probes import probe_main
from experiments.results import read_json, with_minutes, write_probe_docs
from experiments.study import (
    ROOT,
    SUITES,
    Scale,
    collect_demos,
    demo_parts,
    evaluate,
    pretrain,
)
from toolkit.agents.checkpoint import read_metrics

ARM, BASE = "bc-bf16", probe_v40.ARM
SEEDS = (0, 1, 2)
STUDY_OUT = ROOT / "out" / "study-v6"  # the study's demos
BF16 = ("--precision", "bf16")
SPEED_STEPS, SPEED_REPEATS = 400, 2
MAX_DROP, MAX_SEED_DROP = 0.02, 0.05  # set before the run


def run_probe(out: Path, s: Scale, workers: int, seeds: tuple[int, ...] = SEEDS) -> None:
    demos = collect_demos(STUDY_OUT, "demos", demo_parts(s), s, ["--workers", str(workers)])
    for rep in range(SPEED_REPEATS):  # alternated, so the machine's noise hits both alike
        for precision in ("fp32", "bf16"):
            run = out / f"speed-{precision}-{rep}"
            pretrain(out, run, demos, replace(s, bc_steps=SPEED_STEPS), 0, "--precision",
                     precision)  # fmt: skip
    for seed in seeds:  # seed by seed, so a stopped probe has whole seeds
        run_seed(out, s, workers, demos, seed)


def run_seed(
    out: Path, s: Scale, workers: int, demos: Path, seed: int, arm: str = ARM,
    net: tuple[str, ...] = (), train: tuple[str, ...] = (),
) -> Path:  # fmt: skip
    """One seed's bf16 BC (returned, ARM-sK-sSEED; `net`: its network's flags) and `arm`
    trained on from it, evaluated; `train`: training flags for both cycles."""
    bc = pretrain(out, out / f"{arm}-sK-s{seed}", demos, s, seed, *net, *train, *BF16)
    run = pretrain(out, out / f"{arm}-s{seed}", demos, replace(s, bc_steps=STEPS, bc_lr=LR),
                   seed, "--init", str(bc), "--keep", "last", *train, *BF16)  # fmt: skip
    evaluate(out, arm, seed, str(run), SUITES, probe_v40.flights(s), workers)
    return bc


def speeds(out: Path) -> dict[str, float]:
    """Precision -> median samples/s over the speed runs' windows (each run's first window,
    the warm-up, left out)."""
    found: dict[str, list[float]] = {}
    for run in sorted(out.glob("speed-*")):
        rows = [r for r in read_metrics(run) if "samples_per_s" in r][1:]
        found.setdefault(run.name.split("-")[1], []).extend(r["samples_per_s"] for r in rows)
    return {p: statistics.median(v) for p, v in found.items() if v}


def early_stops(out: Path, seeds: list[int]) -> dict[int, int]:
    """Seed -> the step the bf16 BC run stopped at."""
    return {k: max(r["step"] for r in read_metrics(out / f"bc-bf16-sK-s{k}")) for k in seeds}


def verdict(mine: dict[int, float], theirs: dict[int, float]) -> dict | None:
    seeds = sorted(k for k in mine if k in theirs)
    if not seeds:
        return None
    drop = statistics.mean(theirs[k] - mine[k] for k in seeds)
    worst = max(theirs[k] - mine[k] for k in seeds)
    keep = drop <= MAX_DROP and worst <= MAX_SEED_DROP
    return {"seeds": seeds, "drop": drop, "worst_seed_drop": worst, "bf16_ok": keep}


def write_probe(out: Path, docs: Path, s: Scale) -> Path:
    parts = probe_v28.split(out, s, ARM)
    v40, v19 = read_json(docs / "probe_v40.json"), read_json(docs / "probe_v19.json")
    _, recipe_rows = probe_v40.shipped_recipe(docs)
    pooled = probe_v40.beside_bc_more(parts, ARM, v40, recipe_rows)
    lines = [
        "# Probe v44: bf16 training against fp32",
        "",
        "Written by `python -m experiments.probe_v44` from a real run on a 2-core CPU.",
        "",
        f"`{ARM}` is study v6's BC recipe then `{BASE}`'s {STEPS} more steps (cosine from "
        f"{LR:g}, the last step's weights), both under bf16 autocast (`--precision bf16`), "
        f"on study v6's 800 flights. `{BASE}` is the same recipe in fp32 (probe v40's). Both "
        f"fly the first {probe_v19.episodes(s)} scenes of every suite row: `(seen)` pools "
        f"the first {probe_v19.seen(s)}, `(fresh)` the others; pooled over the seeds each "
        f"ran. `{probe_v40.SHIPPED_RECIPE}` is the shipped policy's recipe on seeds 0-2 "
        "(probe v35's), `shipped` the policy shipped before it (probe v11's) and `straight` "
        "the obstacle-blind line (probe v19's, on the same scenes). Success (Wilson 95% "
        "interval). **Bold**: better than the obstacle-blind line on the same scenes; "
        "*(≤ straight)*: not.",
        "",
        *probe_v19.beside(pooled, v19.get("arms", {})),
    ]
    mine = probe_v40.fresh_means(parts, ARM)
    theirs = {int(k): x for k, x in v40["fresh_by_seed"][BASE].items()}
    seeds = sorted(mine)
    data: dict = {"arms": parts, "fresh_by_seed": {ARM: mine, BASE: theirs}}
    cell = lambda m, k: f"{100 * m[k]:.0f}%" if k in m else "–"  # noqa: E731
    stops = early_stops(out, seeds) if seeds else {}
    data["early_stop_step"] = stops
    lines += [
        "Fresh held-out mean of rows, seed by seed, and the step at which each bf16 BC "
        "run stopped early (study v6's fp32 runs stopped at 10.7-12.7k of 24000):",
        "",
        f"| seed | {ARM} | {BASE} (fp32) | bf16 BC stopped at |",
        "|---|---|---|---|",
    ]
    for k in SEEDS:
        lines.append(f"| {k} | {cell(mine, k)} | {cell(theirs, k)} | {stops.get(k, '–')} |")
    rates = speeds(out)
    data["samples_per_s"] = rates
    if {"fp32", "bf16"} <= rates.keys():
        data["bf16_over_fp32"] = ratio = rates["bf16"] / rates["fp32"]
        lines += [
            "",
            f"`toolkit pretrain` on this machine, side by side ({SPEED_REPEATS} "
            f"alternated runs of {SPEED_STEPS} steps per precision, each window with the "
            "fp32 validation pass that pretrain makes every 100 steps): fp32 "
            f"{rates['fp32']:.0f} samples/s, bf16 {rates['bf16']:.0f}: {ratio:.2f}x.",
        ]
    v = verdict(mine, theirs)
    if v is not None:
        data["verdict"] = v
        done = len(v["seeds"]) == len(SEEDS)
        outcome = ("so `auto` keeps picking bf16." if v["bf16_ok"] else
                   "so `auto` should train in fp32.")  # fmt: skip
        lines += ["", f"The rule set before the run: `{ARM}`'s fresh held-out mean, averaged "
                  f"over the seeds that ran, at most {100 * MAX_DROP:.0f} points below "
                  f"`{BASE}`'s on the same seeds, and no seed more than "
                  f"{100 * MAX_SEED_DROP:.0f} below its fp32 twin. On seeds "
                  f"{', '.join(map(str, v['seeds']))}, bf16 minus fp32: "
                  f"{round(-100 * v['drop'], 1) + 0.0:+.1f} points on average, "
                  f"{round(-100 * v['worst_seed_drop'], 1) + 0.0:+.1f} on its worst seed: bf16 "
                  f"{'passes' if v['bf16_ok'] else 'fails'}"
                  f"{', ' + outcome if done else ' (not all seeds have run).'}"]  # fmt: skip
    with_minutes(out, lines, data)
    return write_probe_docs(docs, "probe_v44", lines, data)


def main() -> None:
    probe_main(__doc__, run_probe, write_probe, ROOT / "out" / "probe-v44", SEEDS, scale="v6")


if __name__ == "__main__":
    main()
