"""Probe v30 (issue 13): does an expert that slows near obstacles give labels a policy can
follow?
Probes v20-v23 found the shipped policy's crashes under-steer: over the last second it
commands a median 0.16 sideways (units of top speed) where its labels say 0.52. Which side
to pass an obstacle on is often not decidable from one view, so regression averages the two
sides; labels weighed up (v21), commands scaled at test time (v22) and labels that turn
earlier (v23) did not fix it. A different label can be learned from the view alone: slow
down when an obstacle is near, whichever side the plan passes it on. The average of two
slowed labels is still slow, and a slower drone has more frames to decide and turns the
same sideways command into a sharper turn. Here the expert flies at its cruise speed (2.4
m/s) until within `SLOW` m of an obstacle's surface (beyond the drone's radius), then scales
it down linearly with the gap, to 0.4 of it at contact (`--expert-slow`). That is the one
change, in the demos (the same 200 scenes and DART seeds, flown again) and in DAgger's
relabels:

  bc-slow      probe v10's `bc-taut-wide` recipe (6000 steps, cosine rate from 3e-4, 100
               `columns` + 100 `cylinders` DART flights at noise 0.15, velocity-free labels
               from the 0.35 m expert) on the slowing expert's demos, BC seed 0
  dagger-slow  round 1 of the shipped policy's DAgger (2 iterations of 30 learner flights on
               `cylinders`, +1 m per iteration, 1000 updates) from `bc-slow`, relabelled by
               the slowing expert, on the scenes probe v11's round 1 flew on seed 0

The reference is the shipped policy: the same recipe on the same seed and scenes with the
expert that never slows. Round 1 flies the first 60 scenes of every suite row, as probe v19
flew the shipped policy and the straight line: `(fresh)` are the 40 that no pick has seen.
BC flies the first 20. Decided before the run: slowing counts as better only if round 1
flies at least 79% held-out on the fresh scenes (the shipped policy's 76% plus one standard
error of a 200-flight mean), and it would replace the shipped policy (at a later shipping
step, after a second seed) only at 82% and at least 90% of fresh moved-start, probe v27's
rule.

    python -m experiments.probe_v30   # about 50 min on 2 cores; it resumes
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np

from experiments import probe_v10, probe_v12, probe_v13, probe_v19
from experiments.probe_v7 import SEED
from experiments.probes import probe_main
from experiments.results import (
    compute_spent,
    episodes_by_seed,
    heldout_mean,
    left_bounds_line,
    minutes_line,
    read_json,
    write_probe_docs,
)
from experiments.study import (
    ROOT,
    SHIPPED,
    SUITES,
    Scale,
    collect_demos,
    dagger_rounds,
    evaluate,
)
from experiments.study import pretrain as run_pretrain

SLOW = 1.5  # m of gap under which the expert slows: a cylinder's width or two
BC_ARM = "bc-slow"
DAGGER = "dagger-slow"
SEEDS = (0,)  # the shipped policy's seed
BETTER = 0.79  # fresh held-out mean of round 1 that counts as better (set before the run)
SHIPS, MOVED = 0.82, 0.90  # ... and that would replace the shipped policy (probe v27's)


def labels(s: Scale) -> Scale:
    """`s` with this probe's expert: velocity-free, at probe v10's margin, slowing."""
    return replace(s, expert_margin=probe_v10.WIDE, velocity_gain=0.0, expert_slow=SLOW)


def run_probe(out: Path, s: Scale, workers: int, seeds: tuple[int, ...] = SEEDS) -> None:
    w = ["--workers", str(workers)]
    parts = tuple((family, 0) for family in probe_v10.FAMILIES)
    demos = collect_demos(out, "demos-slow", parts, labels(s), w, prefix="demos-slow")
    recipe = replace(s, bc_steps=probe_v10.wide_steps(s), bc_schedule="cosine")
    chain = labels(probe_v12.chain_scale(s, (probe_v13.round_one(s),)))
    wide = replace(s, eval_episodes=probe_v19.episodes(s))
    for seed in seeds:
        bc = run_pretrain(out, out / f"{BC_ARM}-s{seed}", demos, recipe, seed)
        run = dagger_rounds(out, bc, demos, chain, seed, w, name=DAGGER)
        evaluate(out, dagger_arm(s), seed, str(run), SUITES, wide, workers)
        evaluate(out, BC_ARM, seed, str(bc), SUITES, s, workers)
    # the pace of the expert that never slows, learned: the shipped policy's flights
    evaluate(out, "shipped", SEED, str(SHIPPED), ("heldout",), s, workers)


def dagger_arm(s: Scale) -> str:
    return f"{DAGGER}-it{s.rounds[0].iterations}"


def verdict(fresh: dict) -> str:
    """What the fresh-scene rows of round 1 say, by the rules set before the run."""
    held, moved = heldout_mean(fresh), fresh.get("moved-start", {}).get("success_rate", 0.0)
    if held >= SHIPS and moved >= MOVED:
        return "better, and would replace the shipped policy after a second seed"
    return "better, but would not replace the shipped policy" if held >= BETTER else "not better"


def pace(out: Path, arm: str, s: Scale) -> dict[str, float]:
    """Median steps (0.1 s each) of the successful held-out flights, seen and fresh."""
    eps = [e for e in episodes_by_seed(out, arm).get(SEED, []) if e["row"].startswith("heldout")]
    steps = {
        part: [e["steps"] for e in eps if e["success"] and keep(e["index"])]
        for part, keep in (
            ("seen", lambda i: i < probe_v19.seen(s)),
            ("fresh", lambda i: i >= probe_v19.seen(s)),
        )
    }
    return {part: float(np.median(x)) for part, x in steps.items() if x}


def replays(out: Path, s: Scale, v19: dict) -> str:
    """Whether the shipped policy re-flown here succeeds where it did in probe v19."""
    mine = probe_v19.split(out, s, ("shipped",)).get("shipped (seen)", {}).get("rows", {})
    then = v19.get("shipped (seen)", {}).get("rows", {})
    if not mine or not then:
        return ""
    same = all(round(x["success_rate"], 6) == round(then[r]["success_rate"], 6)
               for r, x in mine.items() if r in then)  # fmt: skip
    return "the same success as probe v19's on every row" if same else "NOT probe v19's success"


def write_probe(out: Path, docs: Path, s: Scale) -> Path:
    arm = dagger_arm(s)
    parts = probe_v19.split(out, s, (arm,))
    v19 = read_json(docs / "probe_v19.json").get("arms", {})
    lines = [
        "# Probe v30: the shipped recipe on labels from an expert that slows near obstacles",
        "",
        "Written by `python -m experiments.probe_v30` from a real run on a 2-core CPU.",
        "",
        f"`{BC_ARM}` is probe v10's `{probe_v10.WIDE_ARM}` recipe on demos whose expert slows "
        f"within {SLOW:g} m of an obstacle (`--expert-slow {SLOW:g}`: its 2.4 m/s cruise "
        "speed scaled down linearly with the gap, to 0.4 of it at contact), the same 200 "
        f"scenes and DART seeds flown again; `{arm}` is the shipped policy's DAgger round 1 "
        "from it, relabelled by the same expert. The shipped policy is the same recipe on "
        "the same seed with the expert that never slows. Round 1 flies the first "
        f"{probe_v19.episodes(s)} scenes of every suite row: `(seen)` pools the first "
        f"{probe_v19.seen(s)}, `(fresh)` the others; the straight line and the shipped "
        "policy are probe v19's, on the same scenes (evaluation is deterministic). Success "
        "(Wilson 95% interval). **Bold**: better than the obstacle-blind line on the same "
        "scenes; *(≤ straight)*: not.",
        "",
    ]
    lines += probe_v19.beside(parts, v19)
    held = probe_v19.part_means(parts, arm)
    data = {"arms": parts, "heldout": held, "slow": SLOW, "better_at": BETTER,
            "ships_at": SHIPS, "moved_at": MOVED}  # fmt: skip
    bc = probe_v19.split(out, s, (BC_ARM,)).get(f"{BC_ARM} (seen)")
    if bc:
        data["bc"] = bc
        old = read_json(docs / "probe_v10.json").get("wide_by_seed", {}).get(str(SEED))
        lines.append(
            f"BC alone (`{BC_ARM}`, the first {probe_v19.seen(s)} scenes per row): held-out "
            f"{heldout_mean(bc['rows']):.0%}, train/columns "
            f"{bc['rows'].get('train/columns', {}).get('success_rate', 0):.0%}, moved-start "
            f"{bc['rows'].get('moved-start', {}).get('success_rate', 0):.0%}"
            + (f" (probe v10's BC without slowing on the same seed: {old:.0%})" if old else "")
            + "."
        )
        lines.append("")
    data["pace"] = {a: p for a in (arm, "shipped") if (p := pace(out, a, s))}
    if data["pace"]:
        lines.append(
            "Median length of the successful held-out flights, 0.1 s a step: "
            + "; ".join(
                f"{a} " + ", ".join(f"{n:g} ({part})" for part, n in p.items())
                for a, p in data["pace"].items()
            )  # fmt: skip
            + " (the shipped policy re-flown on the seen held-out scenes for this"
            + (f"; {same}" if (same := replays(out, s, v19)) else "")
            + ")."
        )
        lines.append("")
    left = {a: left_bounds_line(p) for a, p in ((arm, parts.get(f"{arm} (fresh)")),
            ("shipped", v19.get("shipped (fresh)"))) if p}  # fmt: skip
    if left:
        lines.append(
            "Failed flights on the fresh scenes that left the flight volume rather than hit "
            "an obstacle: " + "; ".join(f"{a} {x}" for a, x in left.items()) + "."
        )
        lines.append("")
    if "fresh" in held:
        fresh = parts[f"{arm} (fresh)"]["rows"]
        data["verdict"] = verdict(fresh)
        shipped = v19.get("shipped (fresh)", {}).get("rows")
        lines.append(
            f"Round 1's held-out mean of rows: {held['seen']:.0%} on the seen scenes, "
            f"{held['fresh']:.0%} on the fresh ones"
            + (f" (the shipped policy: {heldout_mean(shipped):.0%})" if shipped else "")
            + f"; moved-start {fresh['moved-start']['success_rate']:.0%} on the fresh ones. "
            f"The rules set before the run ask {BETTER:.0%} fresh held-out for better, and "
            f"{SHIPS:.0%} with {MOVED:.0%} moved-start to replace the shipped policy: slowing "
            f"is {data['verdict']}."
        )
    data["minutes"] = compute_spent(out)
    if data["minutes"]:
        lines += ["", minutes_line(data["minutes"], "Wall-clock minutes on 2 cores")]
    return write_probe_docs(docs, "probe_v30", lines, data)


def main() -> None:
    probe_main(__doc__, run_probe, write_probe, ROOT / "out" / "probe-v30", seeds=SEEDS)


if __name__ == "__main__":
    main()
