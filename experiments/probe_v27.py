"""Probe v27 (issue 13): seed 1's mirrored round 1 on scenes that no pick has seen.
Probe v26's DAgger round 1 on mirrored samples flew 83% held-out on BC seed 1, every
held-out row at least 75%, the best of any run on the 20 scenes per row that every probe
since v7 flew; on seed 0 it flew 68%. That round was picked after the fact, among two seeds,
on those scenes, so here it flies the first 60 scenes of every row, as probe v19 flew the
shipped policy and the straight line: the 20 seen ones (they should give probe v26's numbers
again) and 40 fresh ones, against probe v19's numbers on the same fresh scenes. No training.

Decided before the run: the round would replace the shipped policy (at a later shipping
step) only if it flies at least 82% held-out on the fresh scenes, the shipped policy's 76%
there plus two standard errors of a 200-flight mean (3 points each), and at least 90% of
the fresh moved-start scenes.

    python -m experiments.probe_v27   # about 15 min on 2 cores, after probe v26's seed 1
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

from experiments import probe_v19
from experiments.probe_v7 import SEED
from experiments.probes import probe_main
from experiments.results import heldout_mean, read_json, write_probe_docs
from experiments.study import ROOT, SUITES, Scale, evaluate

ARM = "mirror-s1"
POLICY = ROOT / "out" / "probe-v26" / "dagger-mirror-s1-r1"  # probe v26's seed-1 round 1
SHIPS = 0.82  # fresh held-out mean that would replace the shipped policy (set before the run)
MOVED = 0.90  # and fresh moved-start success


def run_probe(out: Path, s: Scale, workers: int, policy: Path = POLICY) -> None:
    if not (policy / "actor.safetensors").exists():
        raise SystemExit(
            f"{policy}: no weights; run `python -m experiments.probe_v26 --seeds 0 1` first"
        )
    evaluate(out, ARM, SEED, str(policy), SUITES, replace(s, eval_episodes=probe_v19.episodes(s)),
             workers)  # fmt: skip


def verdict(fresh: dict) -> str:
    """Whether the fresh-scene rows meet the rule set before the run."""
    held, moved = heldout_mean(fresh), fresh.get("moved-start", {}).get("success_rate", 0.0)
    return "would replace" if held >= SHIPS and moved >= MOVED else "does not replace"


def write_probe(out: Path, docs: Path, s: Scale) -> Path:
    parts = probe_v19.split(out, s, (ARM,))
    v19 = read_json(docs / "probe_v19.json").get("arms", {})
    lines = [
        "# Probe v27: probe v26's seed-1 mirrored round 1 on fresh scenes",
        "",
        "Written by `python -m experiments.probe_v27` from a real run on a 2-core CPU.",
        "",
        f"`{ARM}` is probe v26's DAgger round 1 on mirrored samples from BC seed 1 "
        f"(`dagger-mirror-s1-r1`), on the first {probe_v19.episodes(s)} scenes of every "
        f"suite row: `(seen)` pools the first {probe_v19.seen(s)}, the scenes it was picked "
        f"on; `(fresh)` pools the other {probe_v19.episodes(s) - probe_v19.seen(s)}. The "
        "straight line and the shipped policy are probe v19's, on the same scenes (evaluation "
        "is deterministic). Success (Wilson 95% interval). **Bold**: better than the "
        "obstacle-blind line on the same scenes; *(≤ straight)*: not.",
        "",
    ]
    lines += probe_v19.beside(parts, v19)
    held = probe_v19.part_means(parts, ARM)
    data = {"arms": parts, "heldout": held, "ships_at": SHIPS, "moved_at": MOVED}
    if "fresh" in held:
        fresh = parts[f"{ARM} (fresh)"]["rows"]
        data["verdict"] = verdict(fresh)
        shipped = v19.get("shipped (fresh)", {}).get("rows")
        lines.append(
            f"Held-out mean of rows: {held['seen']:.0%} on the seen scenes, {held['fresh']:.0%} "
            "on the fresh ones"
            + (f" (the shipped policy: {heldout_mean(shipped):.0%})" if shipped else "")
            + f"; moved-start {fresh['moved-start']['success_rate']:.0%} on the fresh ones. The "
            f"rule set before the run asks {SHIPS:.0%} and {MOVED:.0%}: the round "
            f"{data['verdict']} the shipped policy."
        )
    return write_probe_docs(docs, "probe_v27", lines, data)


def main() -> None:
    probe_main(__doc__, run_probe, write_probe, ROOT / "out" / "probe-v27")


if __name__ == "__main__":
    main()
