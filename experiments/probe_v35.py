"""Probe v35 (issue 13): the shipped policy's recipe on two more seeds. The shipped policy
is probe v34's `dagger-x4-it2` on seed 0: its BC on four times the demos (71% held-out, a
first run of the same command 77%) and DAgger round 1 from it (82% on the seen scenes, 84%
on the fresh ones). One seed of BC spanned 6 points across two runs, so here the recipe
runs, unchanged, on seeds 1 and 2:

  bc-x4-v35      probe v34's `bc-wide-x4` (the 400 `columns` + 400 `cylinders` DART flights,
                 velocity-free labels from the 0.35 m expert, 24000 steps, cosine rate
                 from 3e-4), BC seeds 1 and 2
  dagger-x4-v35  the shipped policy's DAgger round 1 from it (2 iterations of 30 learner
                 flights on `cylinders`, +1 m per iteration, 1000 updates, relabelled at
                 0.35 m), DAgger seeds 1 and 2
  dagger-x4-v35-fenced  that round inside `toolkit fence` at the defaults, as the README
                 flies the shipped policy (added after seed 1's round had flown)

Round 1 flies the first 60 scenes of every suite row, as probe v19 flew the straight line
and probe v34 the shipped policy (`(fresh)`: the 40 that no pick has seen); BC flies the
first 20 after both seeds' rounds. Decided before the run: the recipe holds if round 1
flies >= 80% fresh held-out (mean of rows) on each seed, probe v34's candidate rule; and it
beats the recipe it replaced (probe v11's, study v5's `dagger`: 73% and 73% on seeds 1
and 2, seen scenes) on each seed. No held-out shape is trained on.

    python -m experiments.probe_v35   # about 100 min on 2 cores, 115 with its demos; resumes

The demos are probe v34's command: hardlinking out/probe-v34/demos-wide-x4 into out/probe-v35
saves their 16 minutes.
"""

from __future__ import annotations

import tempfile
from dataclasses import replace
from pathlib import Path

from experiments import probe_v19, probe_v28, probe_v31, probe_v34, records
from experiments.probes import probe_main
from experiments.results import (
    ROW_ORDER,
    compute_spent,
    heldout_by_seed,
    heldout_mean,
    minutes_line,
    pooled_table,
    read_json,
    targets,
    write_probe_docs,
)
from experiments.study import ROOT, SUITES, Scale, evaluate
from toolkit.agents.ensemble import make_fenced
from toolkit.eval.metrics import wilson_interval
from toolkit.sim.drone import FENCE_MARGIN, FENCE_RATE

BC_ARM, DAGGER = "bc-x4-v35", "dagger-x4-v35"
FENCED = f"{DAGGER}-fenced"  # round 1 inside `toolkit fence`, on the same 60 scenes per row
SEEDS = (1, 2)  # seed 0 is probe v34's
HOLDS = 0.80  # fresh held-out per seed that the recipe must fly (probe v34's candidate rule)


def run_probe(out: Path, s: Scale, workers: int, seeds: tuple[int, ...] = SEEDS) -> None:
    demos = probe_v34.x4_demos(out, s, ["--workers", str(workers)])
    probe_v31.run_seeds(
        out, s, workers, seeds, BC_ARM, DAGGER, demos=demos, bc_steps=probe_v34.steps(s)
    )
    wide = replace(s, eval_episodes=probe_v19.episodes(s))
    for seed in seeds:  # as the README flies the shipped policy (added after seed 1's verdict)
        fenced = out / f"{DAGGER}-s{seed}-fenced-run"
        if not (fenced / "config.json").exists():
            make_fenced(out / f"{DAGGER}-s{seed}-r1", fenced, FENCE_MARGIN, FENCE_RATE)
        evaluate(out, FENCED, seed, str(fenced), SUITES, wide, workers)


def dagger_arm(s: Scale) -> str:
    return probe_v31.dagger_arm(s, DAGGER)


def seed_zero(docs: Path) -> dict[str, dict]:
    """Probe v34's seed-0 round on the same 60 scenes per row, and its BC on the seen 20."""
    v34 = read_json(docs / "probe_v34.json")
    fresh = v34.get("fresh", {})
    parts = {k.replace(probe_v34.FRESH, "shipped-x4-s0"): p for k, p in fresh.items()
             if k.startswith(f"{probe_v34.FRESH} (")}  # fmt: skip
    fenced = {k.replace(probe_v34.FENCED, f"{FENCED}-s0"): p for k, p in fresh.items()
              if k.startswith(f"{probe_v34.FENCED} (")}  # fmt: skip
    bc = v34.get("heldout", {}).get(probe_v34.ARM)
    return {"parts": parts, "fenced": fenced, "bc": {} if bc is None else {"0": bc}}


def merge(parts: list[dict]) -> dict:
    """Pool evaluations that flew different scenes or seeds, row by row, from their counts."""
    rows = {}
    for row in ROW_ORDER:
        got = [p["rows"][row] for p in parts if row in p["rows"]]
        if got:
            n = sum(r["episodes"] for r in got)
            k = round(sum(r["success_rate"] * r["episodes"] for r in got))
            rows[row] = {"episodes": n, "success_rate": k / n,
                         "success_ci": list(wilson_interval(k, n))}  # fmt: skip
            for key in ("collision_rate", "out_of_bounds_rate"):
                rows[row][key] = sum(r[key] * r["episodes"] for r in got) / n
    return {"rows": rows, "seeds": len(parts)}


def by_seed(means: dict[str, float], part: str) -> dict[str, float]:
    """{'K': mean} from the keys 'NAME-sK (part)'."""
    return {k.split(" ")[0].rsplit("-s", 1)[1]: x for k, x in means.items()
            if k.endswith(f"({part})")}  # fmt: skip


def write_probe(out: Path, docs: Path, s: Scale) -> Path:
    arm = dagger_arm(s)
    parts = {k: p for k, p in probe_v28.split(out, s, arm).items() if k.startswith(f"{arm}-s")}
    zero = seed_zero(docs)
    v19 = read_json(docs / "probe_v19.json").get("arms", {})
    lines = [
        "# Probe v35: the shipped policy's recipe on two more seeds",
        "",
        "Written by `python -m experiments.probe_v35` from a real run on a 2-core CPU.",
        "",
        f"`{BC_ARM}` is probe v34's `{probe_v34.ARM}` ({probe_v34.steps(s)} steps on the "
        f"800 wide DART flights) and `{arm}` the shipped policy's DAgger round 1 from it, "
        "both unchanged, on seeds 1 and 2. Round 1 flies the first "
        f"{probe_v19.episodes(s)} scenes of every suite row: `(seen)` pools the first "
        f"{probe_v19.seen(s)}, `(fresh)` the others. `shipped-x4-s0` is the shipped policy "
        "(seed 0 of the same recipe, probe v34); the straight line and `shipped`, the policy "
        "shipped before it (probe v11's), are probe v19's, on the same scenes (evaluation "
        "is deterministic). Success (Wilson 95% interval). **Bold**: "
        "better than the obstacle-blind line on the same scenes; *(≤ straight)*: not.",
        "",
        *probe_v19.beside({**zero["parts"], **parts}, v19),
    ]
    means = {k: heldout_mean(p["rows"]) for k, p in parts.items()}
    data: dict = {"arms": parts, "heldout": means, "holds_at": HOLDS}
    with tempfile.TemporaryDirectory() as tmp:  # study v5's `dagger`: the recipe replaced
        records.restore(probe_v34.STUDY, Path(tmp))
        old = {str(k): x for k, x in heldout_by_seed(Path(tmp), "dagger").items()}
    every = {k: heldout_mean(p["rows"]) for k, p in {**zero["parts"], **parts}.items()}
    seen, fresh = (by_seed(every, part) for part in ("seen", "fresh"))
    bcs = {**zero["bc"]}
    for k, p in probe_v28.split(out, s, BC_ARM).items():
        if k.startswith(f"{BC_ARM}-s") and k.endswith("(seen)"):
            bcs[k.split(" ")[0].rsplit("-s", 1)[1]] = heldout_mean(p["rows"])
    data |= {"seen_by_seed": seen, "fresh_by_seed": fresh, "bc_by_seed": bcs, "study_v5": old}
    lines += ["", "Held-out mean of rows, seed by seed (seed 0: probe v34's run):", ""]
    lines += ["| seed | BC, seen | round 1, seen | round 1, fresh | study v5 `dagger`, seen |",
              "|---|---|---|---|---|"]  # fmt: skip
    cell = lambda m, k: f"{100 * m[k]:.0f}%" if k in m else "–"  # noqa: E731
    for k in sorted(set(seen) | set(fresh) | set(bcs)):
        lines.append(f"| {k} | {cell(bcs, k)} | {cell(seen, k)} | {cell(fresh, k)} | "
                     f"{cell(old, k)} |")  # fmt: skip
    ran = [k for k in map(str, SEEDS) if k in fresh]
    if ran:
        holds = all(fresh[k] >= HOLDS and k in old and seen[k] > old[k] for k in ran)
        data["holds"] = holds
        lines += ["", f"The rule set before the run: round 1 flies at least {100 * HOLDS:.0f}% "
                  "fresh held-out on each new seed and beats study v5's `dagger` (the recipe "
                  f"it replaced) on the seen scenes on each. Seed{'s' * (len(ran) > 1)} "
                  f"{', '.join(ran)}: the "
                  f"recipe {'holds' if holds else 'does not hold'}."]  # fmt: skip
        mean = sum(fresh.values()) / len(fresh)
        lines.append(f"Mean over the {len(fresh)} seeds of round 1's fresh held-out: "
                     f"{100 * mean:.0f}%.")  # fmt: skip
    fenced = {k: p for k, p in probe_v28.split(out, s, FENCED).items()
              if k.startswith(f"{FENCED}-s")}  # fmt: skip
    data["fenced"] = fenced
    pooled = {}
    for name, group in (("round 1", {**zero["parts"], **parts}),
                        ("fenced", {**zero["fenced"], **fenced})):  # fmt: skip
        runs = [p for k, p in group.items() if k.endswith("(fresh)")]
        if len(runs) > 1:
            pooled[f"{name}, {len(runs)} seeds (fresh)"] = merge(runs)
    if pooled and "straight (fresh)" in v19:
        straight = v19["straight (fresh)"]
        data["pooled_fresh"] = pooled
        lines += ["", f"`{FENCED}` is each seed's round 1 inside `toolkit fence` (margin "
                  f"{FENCE_MARGIN} m, rate {FENCE_RATE}/s, as the README flies the shipped "
                  "policy; seed 0: probe v34's `dagger-x4-60-fenced`). The fresh scenes "
                  "seed by seed, then pooled over the seeds:", "",
                  *pooled_table({"straight (fresh)": straight}
                                | {k: p for k, p in {**zero["fenced"], **fenced}.items()
                                   if k.endswith("(fresh)")} | pooled), ""]  # fmt: skip
        for name, merged in pooled.items():
            lines += [f"The issue's targets for `dagger`, on `{name}`:", "",
                      *targets(merged["rows"], straight["rows"]), ""]  # fmt: skip
    data["minutes"] = compute_spent(out)
    if data["minutes"]:
        lines += ["", minutes_line(data["minutes"], "Wall-clock minutes on 2 cores")]
    return write_probe_docs(docs, "probe_v35", lines, data)


def main() -> None:
    probe_main(__doc__, run_probe, write_probe, ROOT / "out" / "probe-v35", seeds=SEEDS)


if __name__ == "__main__":
    main()
