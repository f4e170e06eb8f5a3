"""Probe v45 (issue 13): training flights near the ceiling. `experiments.failures` found that
most of the shipped policy's walls failures leave the flight volume, mostly through its
5 m ceiling: the policy climbs at a wall as if to fly over it, and walls reach past the
ceiling. Every training flight starts and ends 1-2.5 m up, so the policy has never seen
the expert near the ceiling, where it cannot climb and goes around instead. Here 400
training flights start and end anywhere from 1 to 4 m up (`toolkit collect
--endpoint-height 1 4`, the top 1 m under the ceiling): 200 `columns` and 200 `cylinders`,
collect seeds 4-5, the study's expert and noise. On each seed:

  bc-high  probe v44's bf16 BC (study v6's recipe), then `bc-more`'s 8000 steps (cosine
           from 2e-4, the last step's weights) on study v6's 800 flights plus those 400

against probe v44's `bc-bf16`, the same 8000 steps from the same BC on the 800 alone, both
in bf16 on this machine. Both fly the first 60 scenes of every suite row: `(seen)` pools
the first 20, `(fresh)` the other 40. No held-out shape is trained on; the suites keep
their 1-2.5 m starts and goals.

Decided before the run, on the fresh scenes: the high flights are worth adopting if
`bc-high` beats `bc-bf16` on the held-out mean of rows on at least two of the three seeds
and by at least 3 points pooled. Reported beside the rule, not part of it: the walls row,
and how many walls flights of each arm leave through the ceiling.

    python -m experiments.probe_v45   # about 10 min of demos, then about 50 min per seed
"""

from __future__ import annotations

import re
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path

from experiments import failures, probe_v19, probe_v28, probe_v40, probe_v44
from experiments.probe_v37 import LR, STEPS
from experiments.probes import probe_main
from experiments.results import (
    minutes_line,
    pool_summaries,
    read_json,
    rule_line,
    seed_verdict,
    with_minutes,
    write_probe_docs,
)
from experiments.study import (
    ROOT,
    SUITES,
    Scale,
    collect_demos,
    demo_parts,
    evaluate,
    pretrain,
    toolkit,
)

ARM, BASE = "bc-high", probe_v44.ARM
SEEDS = (0, 1, 2)
HEIGHTS = (1.0, 4.0)  # m: start and goal heights of the new flights
NEW_PARTS = tuple((f, k) for f in ("columns", "cylinders") for k in (4, 5))
V44_OUT = ROOT / "out" / "probe-v44"
GAIN = 0.03  # fresh held-out that the high flights must add, pooled (set before the run)


def run_probe(out: Path, s: Scale, workers: int, seeds: tuple[int, ...] = SEEDS) -> None:
    w = ["--workers", str(workers)]
    demos = collect_demos(probe_v44.STUDY_OUT, "demos", demo_parts(s), s, w)
    heights = ("--endpoint-height", *(f"{h:g}" for h in HEIGHTS))
    new = collect_demos(out, "demos-high", NEW_PARTS, s, w, prefix="high", extra=heights)
    train_on_more_flights(out, s, workers, seeds, ARM, demos, new)


def train_on_more_flights(
    out: Path, s: Scale, workers: int, seeds: tuple[int, ...], arm: str, demos: Path, new: Path,
    *extra: str,
) -> None:  # fmt: skip
    """`demos` and `new` merged into out/demos-both; then seed by seed, probe v44's control
    (done if it ran) and `arm`: its bf16 BC trained on for another cycle (probe v37's steps
    and rate, the last step's weights, and `extra` flags) on both, evaluated. A stopped
    probe has whole pairs."""
    both = out / "demos-both"
    if not (both / "meta" / "info.json").exists():
        toolkit(out, "dataset", "merge", str(both), str(demos), str(new))
    for seed in seeds:
        bc = probe_v44.run_seed(V44_OUT, s, workers, demos, seed)
        cycle = replace(s, bc_steps=STEPS, bc_lr=LR)
        run = pretrain(out, out / f"{arm}-s{seed}", both, cycle, seed, "--init", str(bc),
                       "--keep", "last", *extra, *probe_v44.BF16)  # fmt: skip
        evaluate(out, arm, seed, str(run), SUITES, probe_v40.flights(s), workers)


def ceiling_exits(out: Path, arm: str, seeds: list[int]) -> dict:
    """Walls flights, failures and exits through the ceiling of `arm`, over `seeds`."""
    rows = [failures.sorted_failures(out, arm, k)["heldout/walls"] for k in seeds]
    return {k: sum(r[k] for r in rows) for k in ("episodes", "failed", "ceiling")}


def write_probe(out: Path, docs: Path, s: Scale, base_out: Path = V44_OUT) -> Path:
    head = [
        "# Probe v45: training flights near the ceiling",
        "",
        "Written by `python -m experiments.probe_v45` from a real run on a 2-core CPU.",
        "",
        f"`{ARM}` is probe v44's bf16 BC (study v6's recipe) on each seed, trained on for "
        f"{STEPS} more steps of 64 (cosine from {LR:g}, the last step's weights) on study "
        "v6's 800 flights plus 400 whose start and goal heights are drawn from "
        f"{HEIGHTS[0]:g}-{HEIGHTS[1]:g} m (`--endpoint-height`; the suites' are 1-2.5 m). "
        f"`{BASE}` is the same steps from the same BC on the 800 alone (probe v44's).",
    ]
    return write_beside(out, docs, s, ARM, "probe_v45", head, "adding the high flights",
                        "high_adds", base_out, {"heights_m": HEIGHTS})  # fmt: skip


def write_beside(
    out: Path, docs: Path, s: Scale, arm: str, name: str, head: list[str], what: str,
    verdict_key: str, base_out: Path = V44_OUT, data: dict | None = None, gain: float = GAIN,
    then: Callable[[dict, list[int], dict | None], tuple[dict, list[str]]] | None = None,
    **outcome: str,
) -> Path:  # fmt: skip
    """A probe's docs that set `arm` (under `out`) beside probe v44's `bc-bf16` seed by
    seed on the fresh scenes, with the walls flights' ceiling exits and the probes' rule
    (`what` is worth adopting or not, or `rule_line`'s `yes`/`no` in `outcome`). `head`:
    the title and what the arm is; `then(parts, seeds, verdict)` gives a further rule's data
    and lines. Seeds in the probe's earlier docs JSON count where this machine's out/ lacks
    them (a probe resumed on a fresh machine)."""
    means = {a: probe_v40.fresh_means(probe_v28.split(o, s, a), a)
             for a, o in ((arm, out), (BASE, base_out))}  # fmt: skip
    flown = set(means[arm]) & set(means[BASE])  # on this machine
    recorded = read_json(docs / f"{name}.json")
    earlier = with_recorded({}, recorded.get("arms", {}), (arm, BASE))
    for a in (arm, BASE):
        means[a] = dict(sorted({**probe_v40.fresh_means(earlier, a), **means[a]}.items()))
    mine, theirs = means[arm], means[BASE]  # seed -> fresh held-out mean, every seed flown
    seeds = sorted(set(mine) & set(theirs))  # pooled over the seeds both arms flew
    both = set(seeds)
    parts = probe_v28.split(out, s, arm, both) | probe_v28.split(base_out, s, BASE, both)
    if both - flown:
        parts = with_recorded(parts, recorded["arms"], (arm, BASE), both)
    v19 = read_json(docs / "probe_v19.json")
    lines = [
        *head[:-1],
        head[-1] + f" Both fly the first {probe_v19.episodes(s)} scenes of every suite row: "
        f"`(seen)` pools the first {probe_v19.seen(s)}, `(fresh)` the others; pooled over "
        "the seeds each ran. `straight` is the obstacle-blind line and `shipped` the policy "
        "shipped before today's (probe v11's `dagger-wide-it2`), both probe v19's flights on "
        "the same scenes. Success (Wilson 95% interval). **Bold**: better than the obstacle-blind "
        "line on the same scenes; *(≤ straight)*: not.",
        "",
        *probe_v19.beside(
            {
                k: parts[k]
                for a in (BASE, arm)
                for p in ("seen", "fresh")
                if (k := f"{a} ({p})") in parts
            },
            v19.get("arms", {}),
        ),  # fmt: skip
        "Fresh held-out mean of rows, seed by seed:",
        "",
        f"| seed | {arm} | {BASE} |",
        "|---|---|---|",
    ]
    cell = lambda m, k: f"{100 * m[k]:.0f}%" if k in m else "–"  # noqa: E731
    lines += [f"| {k} | {cell(mine, k)} | {cell(theirs, k)} |" for k in SEEDS]
    data = {**(data or {}), "arms": parts, "fresh_by_seed": {arm: mine, BASE: theirs}}
    if here := sorted(both & flown):  # the failures are read from out/
        exits = {arm: ceiling_exits(out, arm, here), BASE: ceiling_exits(base_out, BASE, here)}
        data["walls_ceiling_exits"] = exits
        lines += ["", f"Walls flights on {seeds_text(here)} (all 60 scenes "
                  "per seed): failed, and of those, out through the ceiling: "
                  + "; ".join(f"`{a}` {e['failed']} of {e['episodes']}, {e['ceiling']}"
                              for a, e in exits.items()) + "."]  # fmt: skip
    if seeds:
        n = len(seeds)
        pooled = {f"{a} ({n} seeds)": parts[f"{a} (fresh)"] for a in (arm, BASE)}
        v = seed_verdict({arm: mine, BASE: theirs}, pooled, arm, BASE, seeds, SEEDS, gain)
        data[verdict_key] = v
        lines += ["", rule_line(v, arm, f"`{BASE}`", seeds, SEEDS, gain, what, **outcome)]
        if then is not None:
            more, extra = then(parts, seeds, v)
            data |= more
            lines += extra
    with_minutes(out, lines, data)
    if gone := sorted(both - flown):
        data["minutes_earlier"] = recorded.get("minutes_earlier", recorded.get("minutes", {}))
        lines += ["", f"{seeds_text(gone).capitalize()} are the probe's earlier records: "
                  "their flights went with an earlier machine's out/. "
                  + minutes_line(data["minutes_earlier"], "Their wall-clock minutes")]  # fmt: skip
    return write_probe_docs(docs, name, lines, data)


def seeds_text(seeds: list[int]) -> str:
    """'seed 2' or 'seeds 0, 1'."""
    return f"seed{'s' if len(seeds) > 1 else ''} {', '.join(map(str, seeds))}"


def with_recorded(
    parts: dict, recorded: dict, arms: tuple[str, ...], seeds: set[int] | None = None
) -> dict:
    """`parts` (`probe_v28.split`'s) plus the per-seed parts in `recorded` (an earlier docs
    JSON's) of `arms`' seeds (of `seeds`, where given) that `parts` lacks, each arm's pooled
    parts redone over all of them."""
    merged = dict(parts)
    for key, x in recorded.items():
        m = re.fullmatch(r"(.+)-s(\d+) \((seen|fresh)\)", key)
        if m and m[1] in arms and (seeds is None or int(m[2]) in seeds):
            merged.setdefault(key, x)
    for a in arms:
        for part in ("seen", "fresh"):
            one = re.compile(rf"{re.escape(a)}-s\d+ \({part}\)")
            if got := [x for k, x in sorted(merged.items()) if one.fullmatch(k)]:
                merged[f"{a} ({part})"] = pool_summaries(got)
    return merged


def main() -> None:
    probe_main(__doc__, run_probe, write_probe, ROOT / "out" / "probe-v45", SEEDS, scale="v6")


if __name__ == "__main__":
    main()
