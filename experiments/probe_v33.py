"""Probe v33 (issue 13): the shipped policy inside a fence. Held-out `walls` is the weakest
row, and most of its failures leave the flight volume (study v4's dagger arm: 22 of its 28
walls failures): the walls stand taller than the 5 m ceiling, which no frame shows, and the
policy climbs to pass over them. `toolkit fence` (new) wraps a run so that each axis's
speed toward a face of the scene's bounds is held to `rate` times the distance left to
`margin` short of it: a barrier on the command, as a flight controller's geofence is.

`fenced` is the shipped policy fenced at the defaults (margin 0.5 m, rate 1/s), set from
the drone's velocity lag, not tuned. It and the shipped policy as it flies on this code
(`shipped-now`: rollouts now act on one torch thread, which changes the rounding, so the
flights are not probe v19's to the bit) fly probe v19's 60 scenes per row. Only the fresh
40 count. The seen 20 held-out scenes were flown once while the fence was built (80%
against 77%).

Decided before the run: the README recommends the fence with the shipped policy if on the
fresh scenes `fenced` flies no row below `shipped-now` and a higher held-out mean.

    python -m experiments.probe_v33   # about 10 min on 2 cores; no training
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

from experiments import probe_v19
from experiments.probe_v7 import SEED
from experiments.probes import probe_main
from experiments.results import episodes_by_seed, heldout_mean, read_json, write_probe_docs
from experiments.study import ROOT, SHIPPED, SUITES, Scale, evaluate
from toolkit.agents.ensemble import make_fenced
from toolkit.sim.drone import FENCE_MARGIN as MARGIN
from toolkit.sim.drone import FENCE_RATE as RATE

ARMS = ("shipped-now", "fenced")


def run_probe(out: Path, s: Scale, workers: int) -> None:
    fenced = out / "fenced-run"
    if not (fenced / "config.json").exists():
        make_fenced(SHIPPED, fenced, MARGIN, RATE)
    wide = replace(s, eval_episodes=probe_v19.episodes(s))
    for arm, policy in zip(ARMS, (SHIPPED, fenced), strict=True):
        evaluate(out, arm, SEED, str(policy), SUITES, wide, workers)


def left_volume(out: Path, arm: str, s: Scale) -> int:
    """Fresh-scene flights of `arm` that ended out of the flight volume."""
    eps = episodes_by_seed(out, arm).get(SEED, [])
    return sum(bool(e["out_of_bounds"]) for e in eps if e["index"] >= probe_v19.seen(s))


def verdict(parts: dict) -> str:
    mine, base = parts["fenced (fresh)"]["rows"], parts["shipped-now (fresh)"]["rows"]
    no_loss = all(mine[r]["success_rate"] >= base[r]["success_rate"] for r in base)
    better = heldout_mean(mine) > heldout_mean(base)
    return "recommends" if no_loss and better else "does not recommend"


def write_probe(out: Path, docs: Path, s: Scale) -> Path:
    parts = probe_v19.split(out, s, ARMS)
    v19 = read_json(docs / "probe_v19.json").get("arms", {})
    n, seen = probe_v19.episodes(s), probe_v19.seen(s)
    lines = [
        "# Probe v33: the shipped policy inside a fence",
        "",
        "Written by `python -m experiments.probe_v33` from a real run on a 2-core CPU.",
        "",
        f"`fenced` is the shipped policy (`models/{SHIPPED.name}`) wrapped by `toolkit fence "
        f"--margin {MARGIN} --rate {RATE}`: each axis's speed toward a face of the scene's "
        "bounds is held to the rate times the distance left to the margin short of it. "
        "`shipped-now` is the shipped policy unfenced on this code, whose rollouts act on one "
        "torch thread; `shipped` and `straight` are probe v19's (two threads). Each flew the "
        f"first {n} scenes of every suite row: `(seen)` pools the first {seen}, `(fresh)` the "
        f"other {n - seen}. Success (Wilson 95% interval). **Bold**: better than the "
        "obstacle-blind line on the same scenes; *(≤ straight)*: not.",
        "",
    ]
    lines += probe_v19.beside(parts, v19)
    held = {arm: probe_v19.part_means(parts, arm) for arm in ARMS}
    data = {"arms": parts, "heldout": held, "margin": MARGIN, "rate": RATE}
    if all(f"{a} (fresh)" in parts for a in ARMS):
        data["left_volume_fresh"] = {a: left_volume(out, a, s) for a in ARMS}
        data["verdict"] = verdict(parts)
        lines.append(
            f"Held-out mean of rows on the fresh scenes: `fenced` "
            f"{held['fenced']['fresh']:.0%}, `shipped-now` {held['shipped-now']['fresh']:.0%}. "
            f"Fresh flights that left the flight volume: {data['left_volume_fresh']['fenced']} "
            f"fenced against {data['left_volume_fresh']['shipped-now']}. By the rule set "
            f"before the run, the probe {data['verdict']} the fence with the shipped policy."
        )
    return write_probe_docs(docs, "probe_v33", lines, data)


def main() -> None:
    probe_main(__doc__, run_probe, write_probe, ROOT / "out" / "probe-v33")


if __name__ == "__main__":
    main()
