"""Probe v19 (issue 13): how does the shipped policy fly on scenes that no pick has seen?
Every probe since v7 evaluated on the first 20 scenes of each suite row, and the shipped
policy was picked on those scenes (seed 0's round 1, where its held-out curve peaked: 77%),
so its card flatters it. Here it and the obstacle-blind line fly the first 60 scenes of
every row: the first 20 (they should give probe v12's numbers again, as evaluation is
deterministic) and 40 fresh ones, the unbiased reading of the card's numbers. No training.

    python -m experiments.probe_v19   # about 20 min on 2 cores; it resumes
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

from experiments.probe_v7 import SEED
from experiments.probes import probe_main
from experiments.results import (
    episodes_by_seed,
    heldout_mean,
    pool,
    pooled_table,
    read_json,
    write_probe_docs,
)
from experiments.study import ROOT, SHIPPED, SUITES, Scale, evaluate

SEEN = 20  # scenes per row that every earlier probe flew, the shipped pick's among them
EPISODES = 60  # scenes per row flown here: the seen ones, then fresh ones
ARMS = ("straight", "shipped")


def run_probe(out: Path, s: Scale, workers: int) -> None:
    wide = replace(s, eval_episodes=episodes(s))
    for arm, policy in zip(ARMS, ("straight", str(SHIPPED)), strict=True):
        evaluate(out, arm, SEED, policy, SUITES, wide, workers)


def episodes(s: Scale) -> int:
    """EPISODES at full scale; a smaller scale keeps its own count and a seen part."""
    return EPISODES if s.eval_episodes == Scale.eval_episodes else 2 * s.eval_episodes


def seen(s: Scale) -> int:
    return SEEN if s.eval_episodes == Scale.eval_episodes else s.eval_episodes


def split(out: Path, s: Scale, arms: tuple[str, ...] = ARMS) -> dict[str, dict]:
    """'<arm> (seen)' and '<arm> (fresh)' -> the arm's episodes on scenes index < seen(s)
    and >= seen(s), pooled."""
    parts = {}
    for arm in arms:
        eps = episodes_by_seed(out, arm).get(SEED, [])
        for part, keep in (("seen", lambda i: i < seen(s)), ("fresh", lambda i: i >= seen(s))):
            p = pool([[e for e in eps if keep(e["index"])]])
            if p["rows"]:
                parts[f"{arm} ({part})"] = p
    return parts


def write_probe(out: Path, docs: Path, s: Scale) -> Path:
    parts = split(out, s)
    fresh = episodes(s) - seen(s)
    lines = [
        "# Probe v19: the shipped policy on fresh scenes",
        "",
        "Written by `python -m experiments.probe_v19` from a real run on a 2-core CPU.",
        "",
        f"The shipped policy (`models/{SHIPPED.name}`) and the obstacle-blind straight line "
        f"on the first {episodes(s)} scenes of every suite row: `(seen)` pools the first "
        f"{seen(s)}, the scenes every probe since v7 evaluated on and the shipped policy was "
        f"picked on; `(fresh)` pools the other {fresh}, which no pick has seen. Success "
        "(Wilson 95% interval). **Bold**: better than the obstacle-blind line on the same "
        "scenes; *(≤ straight)*: not.",
        "",
    ]
    for part in ("seen", "fresh"):
        pair = {a: parts[f"{a} ({part})"] for a in ARMS if f"{a} ({part})" in parts}
        if "straight" in pair:
            lines += pooled_table({f"{a} ({part})": p for a, p in pair.items()}) + [""]
    v12 = read_json(docs / "probe_v12.json").get("arms", {}).get("shipped", {}).get("rows", {})
    mine = parts.get("shipped (seen)", {}).get("rows", {})
    if v12 and mine:
        same = all(
            round(mine[r]["success_rate"], 6) == round(v12[r]["success_rate"], 6)
            for r in v12
            if r in mine
        )
        lines.append(
            f"On the seen scenes the shipped policy flies {heldout_pct(mine)} held-out (mean of "
            f"rows), probe v12's evaluation {heldout_pct(v12)}: "
            + (
                "the same on every row, as a deterministic evaluation should be."
                if same
                else "not the same on every row: the evaluation has changed."
            )  # fmt: skip
        )
    held = {k: heldout_mean(p["rows"]) for k, p in parts.items()}
    if "shipped (fresh)" in held and "shipped (seen)" in held:
        lines += [
            "",
            f"Held-out mean of rows: {100 * held['shipped (seen)']:.0f}% on the seen scenes, "
            f"{100 * held['shipped (fresh)']:.0f}% on the fresh ones (the straight line: "
            f"{100 * held.get('straight (seen)', float('nan')):.0f}% and "
            f"{100 * held.get('straight (fresh)', float('nan')):.0f}%).",
        ]
    data = {"arms": parts, "heldout": held, "seen": seen(s), "episodes": episodes(s)}
    return write_probe_docs(docs, "probe_v19", lines, data)


def beside(parts: dict, v19: dict) -> list[str]:
    """The seen and the fresh table: probe v19's straight line and shipped policy (`v19`,
    its "arms"), then `parts` (a `split` of other arms), each only where those arms flew."""
    lines = []
    for part in ("seen", "fresh"):
        table = {f"{a} ({part})": v19[f"{a} ({part})"] for a in ARMS if f"{a} ({part})" in v19}
        mine = {k: p for k, p in parts.items() if k.endswith(f"({part})")}
        if f"straight ({part})" in table and mine:
            lines += pooled_table(table | mine) + [""]
    return lines


def part_means(parts: dict, arm: str) -> dict[str, float]:
    """`arm`'s held-out mean of rows on each part ("seen", "fresh") it flew."""
    return {part: heldout_mean(parts[f"{arm} ({part})"]["rows"]) for part in ("seen", "fresh")
            if f"{arm} ({part})" in parts}  # fmt: skip


def heldout_pct(rows: dict) -> str:
    return f"{100 * heldout_mean(rows):.0f}%"


def main() -> None:
    probe_main(__doc__, run_probe, write_probe, ROOT / "out" / "probe-v19")


if __name__ == "__main__":
    main()
