"""Probe v12 (issue 13): why do later DAgger rounds lose held-out ground? In probes v8, v9
and v11 the held-out curve rose after the first round and fell after the next two (v11's
seed 0: 69 -> 77 -> 73 -> 69). Two things change after round 1: the fallback radius grows
(+1.5 m, then +3 m per iteration, so the learner flies whole courses alone), and every
round's learner flights are on `cylinders`, so the aggregate leans further from `columns`.
Here three chains go on from the shipped policy (probe v11's seed-0 round 1) for one or
two more rounds, relabelled by the 0.35 m expert:

  dagger-grow       the study's round 2 (+1.5 m per iteration, `cylinders`): the control,
                    evaluated on the held-out suite
  dagger-small      round 1's recipe twice more (+1 m per iteration, 1000 updates), on
                    `cylinders`: only the radius differs from the control
  dagger-small-mix  as dagger-small, but the learner flies `columns` in round 2: the
                    family differs too

Each chain's rounds keep probe v11's run names and seeds (rounds 2 and 3, so the same
scenes as its rounds 2 and 3; the control's round 3 did not fit the session). Their
aggregates hold the re-collected wide demos and their own flights, not probe v11's
round-1 flights (out/ went with its machine), so the control
is not probe v11 again. Also evaluated: `straight` (the obstacle-blind floor on these
scenes), `shipped` (where the chains start: iteration 2) and `ensemble-ends`, the three
chains' last rounds as one policy flying their mean command (`toolkit ensemble`; chosen
before any chain was evaluated, so not a pick of the best). An arm `CHAIN-it4` is the
chain after round 2; the bare name is after its last round. Seed 0 throughout. No
held-out shape is trained on; every arm flies the same suite scenes as probes v9-v11.

    python -m experiments.probe_v12   # about 115 min on 2 cores; it resumes
"""

from __future__ import annotations

from dataclasses import replace
from itertools import accumulate
from pathlib import Path

from experiments import probe_v10
from experiments.probe_v7 import SEED
from experiments.probes import probe_main
from experiments.results import (
    compute_spent,
    curve_lines,
    exit_faces,
    flight_rates,
    heldout_by_seed,
    learner_success,
    left_bounds_line,
    minutes_line,
    probe_table,
    read_json,
    write_probe_docs,
)
from experiments.study import (
    ROOT,
    SHIPPED,
    SUITES,
    Round,
    Scale,
    collect_demos,
    dagger_rounds,
    evaluate,
    toolkit,
)

# chain -> its rounds (after the shipped policy's round 1)
SMALL = Round(2, 1.0, 1000)  # round 1's recipe: 2 iterations, +1 m per iteration
CHAINS = {
    "dagger-small": (replace(SMALL, family="cylinders"),) * 2,
    "dagger-small-mix": (replace(SMALL, family="columns"), replace(SMALL, family="cylinders")),
    # the control: the study's round 2, the radius growing (its round 3, 1500 updates at
    # +3 m, did not fit the session once the other chains had run)
    "dagger-grow": (replace(Scale().rounds[1], family="cylinders"),),
}
HELDOUT_ONLY = ("dagger-grow",)  # the control's question is the held-out curve
ENSEMBLE = "ensemble-ends"  # `toolkit ensemble` of every chain's last round, chosen up front
FIRST = 2  # the chains go on from round 1's policy


def chain_scale(s: Scale, rounds: tuple[Round, ...]) -> Scale:
    """The relabelling expert's settings (probe v10's 0.35 m, velocity-free) and the chain's
    rounds."""
    return replace(s, expert_margin=probe_v10.WIDE, velocity_gain=0.0, rounds=rounds)


def ends(rounds: tuple[Round, ...]) -> list[int]:
    """The cumulative DAgger iteration after each of the chain's rounds (shipped: 2)."""
    return list(accumulate((r.iterations for r in rounds), initial=SMALL.iterations))[1:]


def arm_after(chain: str, k: int) -> str:
    """The evaluation arm of the chain's k-th round (from 1): `-itN`, bare after its last."""
    rounds = CHAINS[chain]
    return chain if k == len(rounds) else f"{chain}-it{ends(rounds)[k - 1]}"


def describe(rounds: tuple[Round, ...]) -> str:
    """'round 2: 2 iterations on `cylinders`, +1 m per iteration, 1000 updates; ...'."""
    return "; ".join(
        f"round {k}: {r.iterations} iterations on `{r.family}`, "
        f"+{r.fallback_step:g} m per iteration, {r.steps} updates"
        for k, r in enumerate(rounds, start=FIRST)
    )


def run_probe(out: Path, s: Scale, workers: int) -> None:
    w = ["--workers", str(workers)]
    labels = replace(s, velocity_gain=0.0, expert_margin=probe_v10.WIDE)
    name, prefix = probe_v10.demos_of(probe_v10.WIDE_ARM)
    demos = collect_demos(
        out, name, tuple((f, 0) for f in probe_v10.FAMILIES), labels, w, prefix=prefix
    )
    evaluate(out, "straight", SEED, "straight", SUITES, s, workers)
    evaluate(out, "shipped", SEED, str(SHIPPED), SUITES, s, workers)
    # Round by round across the chains, so a stopped probe has every chain's round 2.
    for k in range(1, max(map(len, CHAINS.values())) + 1):
        for chain, rounds in CHAINS.items():
            if k > len(rounds):
                continue
            c = chain_scale(s, rounds[:k])
            run = dagger_rounds(out, SHIPPED, demos, c, SEED, w, name=chain, first=FIRST)
            suites = ("heldout",) if chain in HELDOUT_ONLY else SUITES
            evaluate(out, arm_after(chain, k), SEED, str(run), suites, s, workers)
    # The three ends as one policy: do chains that differ in their last rounds err apart?
    last = [str(out / f"{c}-s{SEED}-r{FIRST - 1 + len(r)}") for c, r in CHAINS.items()]
    toolkit(out, "ensemble", *last, "--out", str(out / ENSEMBLE))
    evaluate(out, ENSEMBLE, SEED, str(out / ENSEMBLE), SUITES, s, workers)


def write_probe(out: Path, docs: Path, s: Scale) -> Path:
    arms = ("straight", "shipped")
    for chain, rounds in CHAINS.items():
        arms += tuple(arm_after(chain, k) for k in range(1, len(rounds) + 1))
    arms += (ENSEMBLE,)
    pooled, table = probe_table(out, arms)
    v11 = read_json(docs / "probe_v11.json")
    lines = [
        "# Probe v12: the later DAgger rounds' fallback radius and training family",
        "",
        "Written by `python -m experiments.probe_v12` from a real run on a 2-core CPU.",
        "",
        "Every chain starts from the shipped policy (probe v11's `dagger-wide` seed 0 after "
        f"round 1) and runs one or two more rounds of {s.dagger_episodes} learner flights per "
        f"iteration, relabelled by the {probe_v10.WIDE} m expert, retrained at {s.dagger_lr} "
        "on the wide demos and its own flights:",
        "",
        *(f"- `{c}`: {describe(rounds)}" for c, rounds in CHAINS.items()),
        "",
        f"Success, seed 0, "
        f"{s.eval_episodes} episodes per row (Wilson 95% interval). **Bold**: better than "
        "the obstacle-blind line on that row; *(≤ straight)*: not.",
        "",
        *table,
    ]
    curves = {}
    for chain, rounds in CHAINS.items():
        points = [(SMALL.iterations, "shipped")]
        points += [(n, arm_after(chain, k)) for k, n in enumerate(ends(rounds), start=1)]
        held = {n: heldout_by_seed(out, a).get(SEED) for n, a in points}
        curves[chain] = {n: x for n, x in held.items() if x is not None}
    was = {k: v for k, v in v11.get("curve", {}).items() if int(k) >= 2}
    for chain, curve in curves.items():
        if curve:
            head = (f"`{chain}`'s held-out mean of rows per DAgger iteration (probe v11's "
                    "seed 0, its radius growing, in brackets):")  # fmt: skip
            lines += ["", head, "", *curve_lines(curve, was)]
    flights = {c: learner_success(out, c, SEED, FIRST - 1 + len(r)) for c, r in CHAINS.items()}
    for chain, v in flights.items():
        if v:
            lines += ["", f"`{chain}`'s learner-flight success per iteration "
                      f"on new training scenes: {flight_rates(v)}"]  # fmt: skip
    old = {k: v for k, v in v11.get("learner_success", {}).get(str(SEED), {}).items()
           if int(k) >= FIRST}  # fmt: skip
    if old:
        lines += ["", f"(probe v11's seed 0, rounds 2-3 on `cylinders`: {flight_rates(old)})"]
    members = {c: heldout_by_seed(out, c).get(SEED) for c in CHAINS}
    held = heldout_by_seed(out, ENSEMBLE).get(SEED)
    if held is not None and None not in members.values():
        parts = ", ".join(f"`{c}` {100 * x:.0f}%" for c, x in members.items())
        lines += ["", f"`{ENSEMBLE}` flies {100 * held:.0f}% of held-out scenes (mean of rows); "
                  f"its members alone: {parts}."]  # fmt: skip
    lines += ["", "Failed flights that crashed out of the flight volume (floor, ceiling or "
              "sides) rather than into an obstacle, all rows pooled, and the bounds they crossed "
              "(the ends are the start's and the goal's side of the volume):", ""]  # fmt: skip
    lines += [f"- {arm}: {left_bounds_line(p)}{faces(exit_faces(out, arm))}"
              for arm, p in pooled.items() if arm != "straight"]  # fmt: skip
    minutes = compute_spent(out)
    lines += ["", minutes_line(minutes, "Wall-clock minutes per kind of command")]
    data = {"arms": pooled, "curves": curves, "learner_success": flights, "minutes": minutes}
    return write_probe_docs(docs, "probe_v12", lines, data)


def faces(rows: dict[str, dict[str, int]]) -> str:
    """'; through the ceiling 5, the sides 3' from exit_faces, all rows summed."""
    total: dict[str, int] = {}
    for row in rows.values():
        for face, n in row.items():
            total[face] = total.get(face, 0) + n
    ranked = sorted(total.items(), key=lambda kv: -kv[1])
    return "; through the " + ", the ".join(f"{f} {n}" for f, n in ranked) if ranked else ""


def main() -> None:
    probe_main(__doc__, run_probe, write_probe, ROOT / "out" / "probe-v12")


if __name__ == "__main__":
    main()
