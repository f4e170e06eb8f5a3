"""Probe v22 (issue 13): does the shipped policy fly better if it steers harder?
Probe v20 labelled every state the shipped policy visits with the training labels' expert:
over the last second before its crashes it commanded a median 0.16 sideways (units of top
speed) where the labels said 0.52, on the train row and on every held-out row but walls.
It turns to the expert's side, too little. Probe v21's loss weights did not make a policy
steer harder. This probe asks the question without training: `toolkit steer` scales the
shipped policy's command across the goal's direction by a gain (its part toward the goal
unchanged), and the steered policies fly the 60 scenes per row of probe v19, the 20 seen
ones and 40 fresh ones.

  steered-G  `toolkit steer models/uav-cnn-gru-cylinders --gain G`, G = 1.5 and 2

The references are probe v19's evaluations of the shipped policy and the straight line on
the same scenes (deterministic). Decided before the results (and the gains): a gain
replaces the shipped policy only if on the seen scenes it meets the ship rule (82% held-out
mean of rows, 90% moved-start) and on the fresh ones beats the shipped policy's held-out
mean.

    python -m experiments.probe_v22   # about 30 min on 2 cores; it resumes
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

from experiments import probe_v12, probe_v18, probe_v19
from experiments.probe_v7 import SEED
from experiments.probes import probe_main
from experiments.results import (
    episodes_by_seed,
    exit_faces,
    goal_misses,
    heldout_mean,
    left_bounds_line,
    pool,
    pooled_table,
    read_json,
    write_probe_docs,
)
from experiments.study import ROOT, SHIPPED, SUITES, Scale, evaluate, toolkit

GAINS = (1.5, 2.0)
SHIP_HELDOUT, SHIP_MOVED = 0.82, 0.90  # the ship rule every probe since v16 applied


def arm(gain: float) -> str:
    return f"steered-{gain:g}"


def run_probe(out: Path, s: Scale, workers: int) -> None:
    wide = replace(s, eval_episodes=probe_v19.episodes(s))
    for g in GAINS:
        run = out / arm(g)
        toolkit(out, "steer", str(SHIPPED), "--gain", str(g), "--out", str(run))
        evaluate(out, arm(g), SEED, str(run), SUITES, wide, workers)


def write_probe(out: Path, docs: Path, s: Scale) -> Path:
    arms = tuple(arm(g) for g in GAINS)
    ref = read_json(docs / "probe_v19.json").get("arms", {})
    parts = {**ref, **probe_v19.split(out, s, arms)}
    lines = [
        "# Probe v22: the shipped policy steering harder",
        "",
        "Written by `python -m experiments.probe_v22` from a real run on a 2-core CPU.",
        "",
        f"`steered-G` is the shipped policy (`models/{SHIPPED.name}`) through `toolkit steer "
        "--gain G`: each command's part across the direction to the goal is scaled by G, its "
        f"part toward the goal unchanged. Each flew the first {probe_v19.episodes(s)} scenes "
        f"of every suite row: `(seen)` pools the first {probe_v19.seen(s)}, on which the "
        "shipped policy was picked, `(fresh)` the rest. The shipped policy's and the "
        "straight line's rows are probe v19's on the same scenes. Success (Wilson 95% "
        "interval). **Bold**: better than the obstacle-blind line on the same scenes; "
        "*(≤ straight)*: not.",
        "",
    ]
    for part in ("seen", "fresh"):
        names = [f"{a} ({part})" for a in ("straight", "shipped", *arms)]
        table = {n: parts[n] for n in names if n in parts}
        if table:
            lines += pooled_table(table) + [""]
    flown = [a for a in arms if episodes_by_seed(out, a)]
    if flown:
        lines += [
            "Failed flights that crashed out of the flight volume rather than into an "
            "obstacle, all rows and scenes pooled, and the bounds they crossed:",
            "",
        ]
        lines += [f"- {a}: {left_bounds_line(pool(list(episodes_by_seed(out, a).values())))}"
                  f"{probe_v12.faces(exit_faces(out, a))}" for a in flown]  # fmt: skip
        lines += probe_v18.miss_lines({a: goal_misses(out, a) for a in flown}) + [""]
    held = {k: heldout_mean(p["rows"]) for k, p in parts.items()}
    verdicts = {a: verdict(a, parts, held) for a in arms}
    lines += ["Decided before the results: a gain replaces the shipped policy only if on the "
              f"seen scenes it flies {SHIP_HELDOUT:.0%} held-out (mean of rows) and "
              f"{SHIP_MOVED:.0%} moved-start, and on the fresh ones beats the shipped "
              "policy's held-out mean.", ""]  # fmt: skip
    lines += [f"- {a}: {v}" for a, v in verdicts.items() if v]
    data = {"gains": list(GAINS), "arms": {k: v for k, v in parts.items() if k.startswith(arms)},
            "heldout": held, "verdicts": verdicts}  # fmt: skip
    return write_probe_docs(docs, "probe_v22", lines, data)


def verdict(name: str, parts: dict[str, dict], held: dict[str, float]) -> str | None:
    """How `name` stands against the rule, or None before it has flown both parts."""
    seen, fresh = f"{name} (seen)", f"{name} (fresh)"
    if seen not in held or fresh not in held or "shipped (fresh)" not in held:
        return None
    moved = parts[seen]["rows"].get("moved-start", {}).get("success_rate", 0.0)
    passes = (
        held[seen] >= SHIP_HELDOUT and moved >= SHIP_MOVED and held[fresh] > held["shipped (fresh)"]
    )
    return (
        f"seen {100 * held[seen]:.0f}% held-out and {100 * moved:.0f}% moved-start, fresh "
        f"{100 * held[fresh]:.0f}% held-out (the shipped policy: "
        f"{100 * held['shipped (seen)']:.0f}% and {100 * held['shipped (fresh)']:.0f}%): "
        + ("it passes" if passes else "it does not pass")
    )


def main() -> None:
    probe_main(__doc__, run_probe, write_probe, ROOT / "out" / "probe-v22")


if __name__ == "__main__":
    main()
