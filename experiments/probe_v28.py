"""Probe v28 (issue 13): does the `ours` step keep or lift the shipped policy?
The issue's `ours` arm warm-starts a critic on the demos under the DAgger policy, then
fine-tunes with DDPG on the paper's reward. It was last measured in study v3, on an older
recipe: 66% held-out against `dagger`'s 66%, with a 10-point dip on one seed. Here the
study's `ours` step, unchanged (1000 warm-start steps, 3000 env steps on `cylinders`,
TD3+BC weight 0.4, anchor weight 10, 20 held-out `boxes` scenes every 1000 steps), starts
from the shipped policy itself on the demos it was trained on (probe v10's wide demos),
on DDPG seeds 0 and 1. Each fine-tuned policy flies the first 60 scenes of every suite row,
as probe v19 flew the shipped policy and the straight line: the shipped policy was picked
on the first 20, so the comparison that counts is on the 40 fresh ones.

Decided before the run:
- the issue's targets for `ours`: its held-out mean on the fresh scenes, pooled over the
  seeds, at least the shipped policy's there (76%), and no evaluation during fine-tuning
  more than 5 points below where it started, on any seed;
- a fine-tuned policy would replace the shipped one (at a later shipping step) only at 82%
  fresh held-out and 90% fresh moved-start on its own seed, probe v27's bar.

    python -m experiments.probe_v28   # about 25 min per seed on 2 cores; it resumes
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

from experiments import probe_v13, probe_v19
from experiments.probes import probe_main
from experiments.results import (
    compute_spent,
    dip_within,
    episodes_by_seed,
    fine_tune_dips,
    fine_tune_lines,
    heldout_mean,
    minutes_line,
    pool,
    read_json,
    write_probe_docs,
)
from experiments.study import ROOT, SHIPPED, SUITES, Scale, evaluate, fine_tune

ARM = "ours"
SEEDS = (0, 1)  # DDPG seeds, both from the shipped policy
KEEPS = 0.76  # the shipped policy's fresh held-out mean (probe v19): the target
DIP = 0.05  # the largest allowed dip
SHIPS = 0.82  # fresh held-out mean that would replace the shipped policy (probe v27's bar)
MOVED = 0.90  # and fresh moved-start success


def run_probe(
    out: Path,
    s: Scale,
    workers: int,
    seeds: tuple[int, ...] = SEEDS,
    start: Path = SHIPPED,
    prefix: str = "",
) -> None:
    """Each seed's warm-start and fine-tune from `start` (runs PREFIXwarmstart-sSEED and
    PREFIXours-sSEED), evaluated as arm PREFIXours before the next seed trains."""
    demos = probe_v13.wide_demos(out, s, ["--workers", str(workers)])
    wide = replace(s, eval_episodes=probe_v19.episodes(s))
    for seed in seeds:
        ft = fine_tune(out, start, demos, s, seed, prefix=prefix)
        evaluate(out, f"{prefix}{ARM}", seed, str(ft), SUITES, wide, workers)


def split(out: Path, s: Scale, arm: str = ARM, seeds: set[int] | None = None) -> dict[str, dict]:
    """'ARM-sSEED (seen|fresh)' for each seed (of `seeds`, where given) and 'ARM (seen|fresh)'
    pooled over them."""
    by_seed = {k: e for k, e in episodes_by_seed(out, arm).items() if seeds is None or k in seeds}
    parts = {}
    for part, keep in (("seen", lambda i: i < probe_v19.seen(s)),
                       ("fresh", lambda i: i >= probe_v19.seen(s))):  # fmt: skip
        kept = {k: [e for e in eps if keep(e["index"])] for k, eps in by_seed.items()}
        for seed, eps in kept.items():
            if eps:
                parts[f"{arm}-s{seed} ({part})"] = pool([eps])
        if any(kept.values()):
            parts[f"{arm} ({part})"] = pool([eps for eps in kept.values() if eps])
    return parts


def verdict(parts: dict, dips: dict, arm: str = ARM) -> dict[str, str]:
    """The rules set before the run, on the fresh scenes."""
    pooled = parts[f"{arm} (fresh)"]["rows"]
    worst = max((d["dip"] for d in dips.values()), default=float("nan"))
    ships = [
        k.split(" ")[0]
        for k, p in parts.items()
        if k.endswith("(fresh)") and k != f"{arm} (fresh)"
        and heldout_mean(p["rows"]) >= SHIPS
        and p["rows"].get("moved-start", {}).get("success_rate", 0.0) >= MOVED
    ]  # fmt: skip
    return {
        "keeps": "met" if heldout_mean(pooled) >= KEEPS else "missed",
        "dip": "met" if dip_within(worst, DIP) else "missed",
        "replaces": ", ".join(ships) if ships else "none",
    }


def fine_tune_minutes(out: Path, prefix: str = "") -> dict[str, float]:
    """Minutes per kind of command: the demos, and the runs and evaluations of PREFIXours."""

    def mine(row: dict) -> bool:
        parts = Path(row.get("out") or "").parts
        runs = (f"{prefix}warmstart-", f"{prefix}{ARM}-")
        return row["command"] in ("collect", "dataset") or any(p.startswith(runs) for p in parts)

    return compute_spent(out, mine)


def write_probe(out: Path, docs: Path, s: Scale) -> Path:
    what = "the study's `ours` step"
    return write_fine_tune_probe(out, docs, s, "probe_v28", "the `ours` step", what)


def write_fine_tune_probe(
    out: Path, docs: Path, s: Scale, module: str, title: str, what: str, prefix: str = ""
) -> Path:
    """docs/MODULE.md and .json: the fine-tuned seeds beside probe v19's arms on the seen
    and the fresh scenes, the rules, the fine-tuning curves and the minutes spent."""
    arm = f"{prefix}{ARM}"
    parts = split(out, s, arm)
    v19 = read_json(docs / "probe_v19.json").get("arms", {})
    lines = [
        f"# Probe {module[len('probe_') :]}: {title} from the shipped policy",
        "",
        f"Written by `python -m experiments.{module}` from a real run on a 2-core CPU.",
        "",
        f"`{arm}-sN` is the shipped policy (`models/{SHIPPED.name}`) after {what} on DDPG "
        "seed N: a critic warm-started on the shipped policy's demos, then DDPG with the "
        f"paper's reward. Each flew the first {probe_v19.episodes(s)} scenes of every suite "
        f"row: `(seen)` pools the first {probe_v19.seen(s)}, the scenes the shipped policy "
        f"was picked on; `(fresh)` the others. `{arm}` pools the seeds. The straight line "
        "and the shipped policy are probe v19's, on the same scenes (evaluation is "
        "deterministic). Success (Wilson 95% interval). **Bold**: better than the "
        "obstacle-blind line on the same scenes; *(≤ straight)*: not.",
        "",
    ]
    lines += probe_v19.beside(parts, v19)
    dips = fine_tune_dips(out, tuple(sorted(episodes_by_seed(out, arm))), name=arm)
    data = {"arms": parts, "dips": dips, "keeps_at": KEEPS, "dip_at": DIP,
            "ships_at": SHIPS, "moved_at": MOVED}  # fmt: skip
    if f"{arm} (fresh)" in parts:
        data["heldout"] = {k: heldout_mean(p["rows"]) for k, p in parts.items()}
        data["verdict"] = v = verdict(parts, dips, arm)
        shipped = v19.get("shipped (fresh)", {}).get("rows")
        fresh = data["heldout"][f"{arm} (fresh)"]
        by_seed = ", ".join(f"{k.split(' ')[0]} {x:.0%}" for k, x in data["heldout"].items()
                            if k.endswith("(fresh)") and k != f"{arm} (fresh)")  # fmt: skip
        lines += [
            f"Fresh held-out mean of rows: {fresh:.0%} pooled ({by_seed})"
            + (f"; the shipped policy {heldout_mean(shipped):.0%}" if shipped else "")
            + ".",
            "",
            "The rules set before the run:",
            f"- `{arm}` at least the shipped policy's {KEEPS:.0%} fresh held-out: {v['keeps']}.",
            f"- no fine-tuning evaluation more than {DIP * 100:.0f} points below its start: "
            f"{v['dip']}.",
            f"- replaces the shipped policy ({SHIPS:.0%} fresh held-out and {MOVED:.0%} fresh "
            f"moved-start on one seed): {v['replaces']}.",
        ]
    if dips:
        lines += ["", "## Fine-tuning", ""]
        lines += fine_tune_lines(docs, dips, s, "the shipped policy", "the shipped policy",
                                 name=f"{module}_finetune")  # fmt: skip
    minutes = fine_tune_minutes(out, prefix)
    if minutes:
        data["minutes"] = minutes
        lines += ["", minutes_line(minutes, "Wall-clock minutes per kind of command")]
    return write_probe_docs(docs, module, lines, data)


def main() -> None:
    probe_main(__doc__, run_probe, write_probe, ROOT / "out" / "probe-v28", seeds=SEEDS)


if __name__ == "__main__":
    main()
