"""Probe v11 (issue 13): DAgger on labels with room. Probe v10's BC on the 0.35 m expert's
labels (`bc-taut-wide`) flew 66% held-out pooled over two BC seeds, a few points above the
default-margin runs; probe v9's DAgger rounds on default-margin labels took its BC from
60% to 62% (72% after round 2). Here the same DAgger rounds (study v3's, unchanged) run
from each `bc-taut-wide` seed, with the learner's states relabelled by the same 0.35 m
expert that gave its demos: DAgger and the wide labels, together. No held-out shape is
trained on; every arm flies the same suite scenes as probes v9-v10 and the study.

Arms:
  straight          the obstacle-blind line: the floor on these scenes
  expert-wide       the 0.35 m expert: the labels' source (the ceiling)
  bc-taut-wide      probe v10's arm, BC seeds 0 and 1 (one set of demos)
  dagger-wide       each bc-taut-wide seed, then the DAgger rounds relabelled at 0.35 m
  dagger-wide-it2   each seed's dagger-wide after its first round (every suite): seed 0's
                    curve peaked there, like probes v8's and v9's, so it is an arm of its
                    own, and seed 1's is the check of that choice
  dagger-wide-it4   seed 0's dagger-wide after round 2 (held-out only): the curve

Probe v10's demos and BC runs are taken from out/probe-v10 where they are there (the same
commands, so the same outputs); without them they are rebuilt here (about 40 min more).

    python -m experiments.probe_v11   # about 115 min on 2 cores; it resumes
"""

from __future__ import annotations

import json
import shutil
from dataclasses import replace
from pathlib import Path

from experiments import probe_v10
from experiments.probe_v7 import SEED
from experiments.probes import probe_main
from experiments.results import (
    compute_spent,
    curve_lines,
    dagger_curve,
    flight_rates,
    heldout_by_seed,
    learner_success,
    left_bounds_line,
    minutes_line,
    probe_table,
    read_json,
    write_probe_docs,
)
from experiments.study import ROOT, SUITES, Scale, dagger_rounds, evaluate

BC, DAGGER = probe_v10.WIDE_ARM, "dagger-wide"
SEEDS = probe_v10.WIDE_SEEDS  # each BC seed gets its own DAgger chain
ARMS = ("straight", "expert-wide", BC, DAGGER)
REFERENCE = "dagger-taut-long"  # probe v9's DAgger, relabelled at the default margin
V9_WHAT = "its BC and relabels at the default margin, the same DAgger rounds"
V10 = ROOT / "out" / "probe-v10"


def run_probe(out: Path, s: Scale, workers: int) -> None:
    w = ["--workers", str(workers)]
    adopt(V10, out)
    wide = replace(s, expert_margin=probe_v10.WIDE, velocity_gain=0.0)
    evaluate(out, "straight", SEED, "straight", SUITES, s, workers)
    evaluate(out, "expert-wide", SEED, "expert", SUITES, wide, workers)
    for seed in SEEDS:
        bc = probe_v10.build_bc(out, BC, s, w, seed)
        evaluate(out, BC, seed, str(bc), SUITES, s, workers)
        demos = out / probe_v10.demos_of(BC)[0]
        dagger = dagger_rounds(out, bc, demos, wide, seed, w, name=DAGGER)
        evaluate(out, DAGGER, seed, str(dagger), SUITES, s, workers)
        # The curve (seed 0), and round 1's policy on every suite and seed: seed 0's
        # held-out curve, like probes v8's and v9's, peaked after the first round.
        for r, n in enumerate(s.round_ends()[:-1], start=1):
            run = str(out / f"{DAGGER}-s{seed}-r{r}")
            if r == 1:
                evaluate(out, round_one(s), seed, run, SUITES, s, workers)
            elif seed == SEED:
                evaluate(out, f"{DAGGER}-it{n}", seed, run, ("heldout",), s, workers)


def round_one(s: Scale) -> str:
    """The arm of DAgger's first round: the policy after its last iteration."""
    return f"{DAGGER}-it{s.round_ends()[0]}"


def adopt(source: Path, out: Path) -> list[str]:
    """Copy probe v10's runs of the commands this probe shares with it (its wide demos, its
    BC seeds and their evaluations) into `out`, with their compute.jsonl rows re-pointed, so
    the study's resume check skips them. Nothing is copied into an `out` that has its own
    compute.jsonl, or from a `source` without one."""
    log = source / "compute.jsonl"
    if (out / "compute.jsonl").exists() or not log.exists():
        return []
    names = ["demos-wide", "demos-wide-columns", "demos-wide-cylinders"]
    names += [f"{BC}-s{k}" for k in SEEDS]
    names += [f"eval/{a}" for a in ("straight-0", "expert-wide-0", *(f"{BC}-{k}" for k in SEEDS))]
    copied = [n for n in names if (source / n).is_dir()]
    rows = []
    for line in log.read_text().splitlines():
        row = json.loads(line)
        where = row.get("out") or ""
        if any(where == str(source / n) or where.startswith(f"{source / n}/") for n in copied):
            rows.append(line.replace(str(source), str(out)))
    for n in copied:
        shutil.copytree(source / n, out / n, dirs_exist_ok=True)
    out.mkdir(parents=True, exist_ok=True)
    (out / "compute.jsonl").write_text("".join(f"{r}\n" for r in rows))
    print(f"+ adopted {len(copied)} runs of {source}", flush=True)
    return copied


def write_probe(out: Path, docs: Path, s: Scale) -> Path:
    arms, table = probe_table(out, (*ARMS[:-1], round_one(s), DAGGER))
    v9 = read_json(docs / "probe_v9.json")
    lines = [
        "# Probe v11: DAgger on the wide expert's labels",
        "",
        "Written by `python -m experiments.probe_v11` from a real run on a 2-core CPU.",
        "",
        f"`{BC}` is probe v10's BC (100 `columns` + 100 `cylinders` DART flights, labels from "
        f"the {probe_v10.WIDE} m expert, 6000 steps of 64, cosine rate from {s.bc_lr}). "
        f"`{DAGGER}` runs probe v9's DAgger rounds ({len(s.rounds)} rounds, "
        f"{s.round_ends()[-1]} iterations of {s.dagger_episodes} learner flights on new "
        f"`cylinders` scenes) from it, relabelled by the same {probe_v10.WIDE} m expert; "
        f"`{round_one(s)}` is its policy after the first round. Success, {s.eval_episodes} "
        f"episodes per row per seed (Wilson 95% interval); `{BC}`, `{round_one(s)}` and "
        f"`{DAGGER}` pool seeds {', '.join(map(str, SEEDS))}. **Bold**: better "
        "than the obstacle-blind line on that row; *(≤ straight)*: not.",
        "",
        *table,
        *probe_v10.reference(v9, arms["straight"]["rows"], REFERENCE, V9_WHAT),
    ]
    by_seed = {arm: heldout_by_seed(out, arm) for arm in (BC, round_one(s), DAGGER)}
    lines += ["", "Held-out mean of rows, seed by seed:", ""]
    lines += [f"- {arm}: " + ", ".join(f"seed {k} {100 * x:.0f}%" for k, x in v.items())
              for arm, v in by_seed.items() if v]  # fmt: skip
    curve = dagger_curve(out, s.round_ends(), BC, DAGGER, SEED)
    if curve:
        head = (f"Seed {SEED}'s held-out mean of rows after each DAgger round (0: its BC; "
                f"probe v9's `{REFERENCE}` on default-margin labels in brackets):")  # fmt: skip
        lines += ["", head, "", *curve_lines(curve, v9.get("curve"))]
    flights = {k: learner_success(out, DAGGER, k, len(s.rounds)) for k in SEEDS}
    for k, v in flights.items():
        if v:
            lines += ["", f"Seed {k}'s learner-flight success on new training scenes, per "
                      f"DAgger iteration: {flight_rates(v)}"]  # fmt: skip
    old = v9.get("learner_success", {}).get(REFERENCE, {})
    if old:
        lines += ["", f"(probe v9's `{REFERENCE}`: {flight_rates(old)})"]
    lines += ["", "Failed flights that crashed out of the flight volume (floor, ceiling or "
              "sides) rather than into an obstacle, all rows pooled:", ""]  # fmt: skip
    lines += [f"- {arm}: {left_bounds_line(p)}" for arm, p in arms.items() if arm != "straight"]
    minutes = compute_spent(out)
    lines += ["", minutes_line(minutes, "Wall-clock minutes per kind of command, probe v10's "
                               "adopted runs included")]  # fmt: skip
    data = {"arms": arms, "by_seed": by_seed, "curve": curve, "learner_success": flights,
            "minutes": minutes}  # fmt: skip
    return write_probe_docs(docs, "probe_v11", lines, data)


def main() -> None:
    probe_main(__doc__, run_probe, write_probe, ROOT / "out" / "probe-v11")


if __name__ == "__main__":
    main()
