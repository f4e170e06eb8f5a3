"""Probe v9 (issue 13): do taut expert plans make labels consistent, and does BC fly better
on them? Two planner seeds' plans for one scene used to differ by 0.3-0.7 m even on the
same side of every column, because string pulling keeps the vertices the RRT happened to
sample; labels then disagreed by 0.59 action units at the 95th percentile (target 0.2).
The expert's plan is now pulled taut (`toolkit/collect/tighten.py`): the locally shortest
path of its side. Here the label disagreement is measured with and without that, and
probe v7's two 6000-step BC arms are rebuilt on the taut expert's labels, with nothing
else changed. No held-out shape is trained on; every arm flies the same suite scenes as
the study's and probe v7's.

Arms (seed 0):
  straight          the obstacle-blind line: the floor on these scenes
  expert            the taut-plan expert itself (the labels' source; the ceiling)
  bc-taut-long      probe v7's `bc-long` (velocity-free labels, 6000 steps) on taut labels
  bc-taut-vel-long  probe v7's `bc-vel-long` (the velocity term) on taut labels
  dagger-taut-long  bc-taut-long, then probe v8's DAgger rounds (study v3's, unchanged),
                    relabelling with the taut expert: probe v8's `dagger-long` on taut labels
  dagger-taut-long-itN  dagger-taut-long after round 1 and 2 (held-out only): the curve

    python -m experiments.probe_v9   # about 115 min on 2 cores; it resumes
"""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import numpy as np

from experiments.probe_v7 import CHAINS as V7_CHAINS
from experiments.probe_v7 import SEED, build_bc
from experiments.probes import probe_main
from experiments.results import (
    ROW_ORDER,
    compute_spent,
    curve_lines,
    dagger_curve,
    final_losses,
    flight_rates,
    learner_success,
    marked_cell,
    minutes_line,
    probe_table,
    read_json,
    write_probe_docs,
)
from experiments.study import ROOT, SUITES, Scale, dagger_rounds, evaluate
from toolkit.collect.planner import PlannerConfig

# arm -> the probe v7 chain it rebuilds on taut labels
CHAINS = {"bc-taut-long": "bc-long", "bc-taut-vel-long": "bc-vel-long"}
DAGGER, DAGGER_START = "dagger-taut-long", "bc-taut-long"
ARMS = ("straight", "expert", *CHAINS, DAGGER)
CONSISTENCY_SCENES = 20


def run_probe(out: Path, s: Scale, workers: int) -> None:
    w = ["--workers", str(workers)]
    consistency(out)
    evaluate(out, "straight", SEED, "straight", SUITES, s, workers)
    evaluate(out, "expert", SEED, "expert", SUITES, s, workers)
    for arm, chain in CHAINS.items():
        bc, _ = build_bc(out, chain, s, w)
        evaluate(out, arm, SEED, str(bc), SUITES, s, workers)
    # probe v8's dagger-long, relabelled by the taut expert (the default one)
    chain = CHAINS[DAGGER_START]
    bc, demos = build_bc(out, chain, s, w)
    labels = replace(s, velocity_gain=V7_CHAINS[chain][1])
    dagger = dagger_rounds(out, bc, demos, labels, SEED, w, name=DAGGER)
    evaluate(out, DAGGER, SEED, str(dagger), SUITES, s, workers)
    for r, n in enumerate(s.round_ends()[:-1], start=1):
        run = str(out / f"{DAGGER}-s{SEED}-r{r}")
        evaluate(out, f"{DAGGER}-it{n}", SEED, run, ("heldout",), s, workers)


def consistency(out: Path) -> dict:
    """The bench's label-disagreement figures, taut and string-pulled plans, on the same
    noisy-flight states (cached in out/consistency.json)."""
    from toolkit.benchmarks.bench_collect import noisy_flight_gaps

    path = out / "consistency.json"
    if path.exists():
        return json.loads(path.read_text())
    print(f"+ label consistency on {CONSISTENCY_SCENES} columns scenes", flush=True)
    figures = {}
    for name, taut in (("string-pulled", False), ("taut", True)):
        gaps = noisy_flight_gaps(CONSISTENCY_SCENES, PlannerConfig(taut=taut))
        figures[name] = {
            "median": float(np.median(gaps)),
            "p95": float(np.percentile(gaps, 95)),
            "over_0.2": float(np.mean(gaps > 0.2)),
            "states": len(gaps),
        }
    out.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(figures, indent=1))
    return figures


def write_probe(out: Path, docs: Path, s: Scale) -> Path:
    arms, table = probe_table(out, ARMS)
    figures = consistency(out)
    lines = [
        "# Probe v9: taut expert plans",
        "",
        "Written by `python -m experiments.probe_v9` from a real run on a 2-core CPU.",
        "",
        f"Label disagreement between two planner seeds on the states of noisy flights "
        f"(std 0.3 on the command) through {CONSISTENCY_SCENES} `columns` scenes, in action "
        "units (targets: median <= 0.05, 95th percentile <= 0.2):",
        "",
        "| plan | median | 95th percentile | states over 0.2 |",
        "|---|---|---|---|",
        *(
            f"| {k} | {v['median']:.3f} | {v['p95']:.3f} | {100 * v['over_0.2']:.1f}% |"
            for k, v in figures.items()
        ),
        "",
        f"Success, seed 0, {s.eval_episodes} episodes per row (Wilson 95% interval). Each BC "
        "arm is probe v7's arm of the same recipe (100 `columns` + 100 `cylinders` DART "
        "flights, 6000 steps of 64, cosine rate from 3e-4) on the taut expert's labels; "
        f"`{DAGGER}` runs probe v8's DAgger rounds ({len(s.rounds)} rounds, "
        f"{s.round_ends()[-1]} iterations of {s.dagger_episodes} learner flights on new "
        f"`cylinders` scenes, relabelled by the taut expert) from `{DAGGER_START}`. "
        "**Bold**: better than the obstacle-blind line on that row; *(≤ straight)*: not.",
        "",
        *table,
        *reference(docs, arms["straight"]["rows"]),
    ]
    losses = final_losses(out, {arm: f"{chain}-s{SEED}" for arm, chain in CHAINS.items()})
    old = _probe_v7(docs).get("losses", {})
    lines += ["", "BC loss (MSE to the expert's label) at the last step: training batches, "
              "held-out demo episodes (probe v7's run of the recipe in brackets):", ""]  # fmt: skip
    for arm, chain in CHAINS.items():
        if arm in losses:
            m, v7 = losses[arm], old.get(chain)
            was = f" ({v7['train_loss']:.4f}, {v7['val_loss']:.4f})" if v7 else ""
            lines.append(
                f"- {arm}: step {m['step']}, {m['train_loss']:.4f}, {m['val_loss']:.4f}{was}"
            )
    curve = dagger_curve(out, s.round_ends(), DAGGER_START, DAGGER)
    flights = learner_success(out, DAGGER, SEED, len(s.rounds))
    v8 = read_json(docs / "probe_v8.json")
    if curve:
        lines += ["", f"{DAGGER}'s held-out mean of rows after each DAgger round (0: its BC; "
                  "probe v8's `dagger-long` on string-pulled labels in brackets):", ""]  # fmt: skip
        lines += curve_lines(curve, v8.get("curve"))
    if flights:
        old = v8.get("learner_success", {}).get("dagger-long", {})
        was = f" (probe v8: {flight_rates(old)})" if old else ""
        lines += ["", "Learner-flight success on new training scenes, per DAgger iteration: "
                  + flight_rates(flights) + was]  # fmt: skip
    minutes = compute_spent(out)
    lines += ["", minutes_line(minutes, "Wall-clock minutes per kind of command")]
    data = {"consistency": figures, "arms": arms, "losses": losses, "minutes": minutes,
            "curve": curve, "learner_success": {DAGGER: flights}}  # fmt: skip
    return write_probe_docs(docs, "probe_v9", lines, data)


def reference(docs: Path, straight: dict) -> list[str]:
    """Probe v7's arms of the same recipes on string-pulled labels, as it recorded them
    (the same suite scenes), marked against this run's straight line."""
    old = _probe_v7(docs).get("arms")
    if not old:
        return []
    lines = ["", "Probe v7's runs of the same recipes, on the string-pulled expert's labels:", ""]
    lines += ["| arm | " + " | ".join(ROW_ORDER) + " | held-out mean |"]
    lines += ["|---|" + "---|" * (len(ROW_ORDER) + 1)]
    for chain in CHAINS.values():
        rows = old.get(chain, {}).get("rows", {})
        if rows:
            cells = [marked_cell(rows[r], straight[r]) if r in rows else "" for r in ROW_ORDER]
            held = [v["success_rate"] for r, v in rows.items() if r.startswith("heldout/")]
            lines.append(
                f"| {chain} (v7) | " + " | ".join(cells) + f" | {100 * np.mean(held):.0f}% |"
            )
    return lines


def _probe_v7(docs: Path) -> dict:
    return read_json(docs / "probe_v7.json")


def main() -> None:
    probe_main(__doc__, run_probe, write_probe, ROOT / "out" / "probe-v9")


if __name__ == "__main__":
    main()
