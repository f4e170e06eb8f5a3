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
    episodes_by_seed,
    fine_tune_dips,
    fine_tune_lines,
    heldout_mean,
    minutes_line,
    pool,
    pooled_table,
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
    out: Path, s: Scale, workers: int, seeds: tuple[int, ...] = SEEDS, start: Path = SHIPPED
) -> None:
    """Each seed's warm-start and fine-tune from `start`, evaluated before the next seed."""
    demos = probe_v13.wide_demos(out, s, ["--workers", str(workers)])
    wide = replace(s, eval_episodes=probe_v19.episodes(s))
    for seed in seeds:
        ft = fine_tune(out, start, demos, s, seed)
        evaluate(out, ARM, seed, str(ft), SUITES, wide, workers)


def split(out: Path, s: Scale) -> dict[str, dict]:
    """'ours-sSEED (seen|fresh)' for each seed and 'ours (seen|fresh)' pooled over them."""
    by_seed = episodes_by_seed(out, ARM)
    parts = {}
    for part, keep in (("seen", lambda i: i < probe_v19.seen(s)),
                       ("fresh", lambda i: i >= probe_v19.seen(s))):  # fmt: skip
        kept = {k: [e for e in eps if keep(e["index"])] for k, eps in by_seed.items()}
        for seed, eps in kept.items():
            if eps:
                parts[f"{ARM}-s{seed} ({part})"] = pool([eps])
        if any(kept.values()):
            parts[f"{ARM} ({part})"] = pool([eps for eps in kept.values() if eps])
    return parts


def verdict(parts: dict, dips: dict) -> dict[str, str]:
    """The rules set before the run, on the fresh scenes."""
    pooled = parts[f"{ARM} (fresh)"]["rows"]
    worst = max((d["dip"] for d in dips.values()), default=float("nan"))
    ships = [
        k.split(" ")[0]
        for k, p in parts.items()
        if k.endswith("(fresh)") and k != f"{ARM} (fresh)"
        and heldout_mean(p["rows"]) >= SHIPS
        and p["rows"].get("moved-start", {}).get("success_rate", 0.0) >= MOVED
    ]  # fmt: skip
    return {
        "keeps": "met" if heldout_mean(pooled) >= KEEPS else "missed",
        "dip": "met" if round(worst, 9) <= DIP else "missed",  # 0.75 - 0.7 is 0.05 here
        "replaces": ", ".join(ships) if ships else "none",
    }


def write_probe(out: Path, docs: Path, s: Scale) -> Path:
    parts = split(out, s)
    v19 = read_json(docs / "probe_v19.json").get("arms", {})
    lines = [
        "# Probe v28: the `ours` step from the shipped policy",
        "",
        "Written by `python -m experiments.probe_v28` from a real run on a 2-core CPU.",
        "",
        f"`{ARM}-sN` is the shipped policy (`models/{SHIPPED.name}`) after the study's `ours` "
        "step on DDPG seed N: a critic warm-started on the shipped policy's demos, then DDPG "
        "with the paper's reward. Each flew the first "
        f"{probe_v19.episodes(s)} scenes of every suite row: `(seen)` pools the first "
        f"{probe_v19.seen(s)}, the scenes the shipped policy was picked on; `(fresh)` the "
        "others. `ours` pools the seeds. The straight line and the shipped policy are probe "
        "v19's, on the same scenes (evaluation is deterministic). Success (Wilson 95% "
        "interval). **Bold**: better than the obstacle-blind line on the same scenes; "
        "*(≤ straight)*: not.",
        "",
    ]
    for part in ("seen", "fresh"):
        table = {f"{a} ({part})": v19[f"{a} ({part})"] for a in ("straight", "shipped")
                 if f"{a} ({part})" in v19}  # fmt: skip
        table.update({k: v for k, v in parts.items() if k.endswith(f"({part})")})
        if f"straight ({part})" in table and len(table) > 2:
            lines += pooled_table(table) + [""]
    dips = fine_tune_dips(out, tuple(sorted(episodes_by_seed(out, ARM))))
    data = {"arms": parts, "dips": dips, "keeps_at": KEEPS, "dip_at": DIP,
            "ships_at": SHIPS, "moved_at": MOVED}  # fmt: skip
    if f"{ARM} (fresh)" in parts:
        data["heldout"] = {k: heldout_mean(p["rows"]) for k, p in parts.items()}
        data["verdict"] = v = verdict(parts, dips)
        shipped = v19.get("shipped (fresh)", {}).get("rows")
        fresh = data["heldout"][f"{ARM} (fresh)"]
        by_seed = ", ".join(f"{k.split(' ')[0]} {x:.0%}" for k, x in data["heldout"].items()
                            if k.endswith("(fresh)") and k != f"{ARM} (fresh)")  # fmt: skip
        lines += [
            f"Fresh held-out mean of rows: {fresh:.0%} pooled ({by_seed})"
            + (f"; the shipped policy {heldout_mean(shipped):.0%}" if shipped else "")
            + ".",
            "",
            "The rules set before the run:",
            f"- `ours` at least the shipped policy's {KEEPS:.0%} fresh held-out: {v['keeps']}.",
            f"- no fine-tuning evaluation more than {DIP * 100:.0f} points below its start: "
            f"{v['dip']}.",
            f"- replaces the shipped policy ({SHIPS:.0%} fresh held-out and {MOVED:.0%} fresh "
            f"moved-start on one seed): {v['replaces']}.",
        ]
    if dips:
        lines += ["", "## Fine-tuning", ""]
        lines += fine_tune_lines(docs, dips, s, "the shipped policy", "the shipped policy",
                                 name="probe_v28_finetune")  # fmt: skip
    minutes = compute_spent(out)
    if minutes:
        data["minutes"] = minutes
        lines += ["", minutes_line(minutes, "Wall-clock minutes per kind of command")]
    return write_probe_docs(docs, "probe_v28", lines, data)


def main() -> None:
    probe_main(__doc__, run_probe, write_probe, ROOT / "out" / "probe-v28", seeds=SEEDS)


if __name__ == "__main__":
    main()
