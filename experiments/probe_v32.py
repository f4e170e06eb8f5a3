"""Probe v32 (issue 13): does mirroring lift the shipped recipe on a third seed?
Probe v26 trained the shipped recipe on left-right mirrored samples (`--mirror`): round 1
flew 68% and 83% held-out on seeds 0 and 1 on the 20 seen scenes per row, against 74% and
73% unmirrored (probe v25, the same channels-last layout), and seed 1's flew 80% of the 40
fresh scenes per row (probe v27). One seed up and one down leaves mirroring undecided.
Probe v31 has since run the unmirrored recipe on seed 2 on the first 60 scenes per row
(68% seen, 77% fresh, 74% on all 60). Here the same seed runs mirrored, so each seed has
both arms on the same scenes:

  bc-v32      probe v10's `bc-taut-wide` recipe (6000 steps, cosine rate from 3e-4, the
              100 `columns` + 100 `cylinders` DART flights, velocity-free labels from the
              0.35 m expert) with `--mirror`, BC seed 2
  dagger-v32  round 1 of the shipped policy's DAgger (2 iterations of 30 learner flights on
              `cylinders`, +1 m per iteration, 1000 updates, relabelled at 0.35 m) from it,
              retraining with `--mirror`, DAgger seed 2 (probe v31's scenes)

Round 1 flies the first 60 scenes of every suite row, BC the first 20, as in probe v31.
Decided before the run:
- mirroring counts as a lift on this seed only if round 1 flies at least 79% held-out on
  all 60 scenes per row (probe v31's 74% plus two standard errors of a 300-flight mean,
  about 5 points) with at least 90% moved-start;
- it would replace the shipped policy (at a later shipping step) only at 82% fresh held-out
  with 90% fresh moved-start, probe v27's rule.

    python -m experiments.probe_v32   # about 40 min on 2 cores; it resumes
"""

from __future__ import annotations

from pathlib import Path

from experiments import probe_v19, probe_v28, probe_v31
from experiments.probes import probe_main
from experiments.results import (
    compute_spent,
    heldout_mean,
    minutes_line,
    read_json,
    write_probe_docs,
)
from experiments.study import ROOT, Scale
from toolkit.agents.checkpoint import read_metrics

BC_ARM = "bc-v32"
DAGGER = "dagger-v32"
SEEDS = (2,)  # probe v26 ran seeds 0 and 1 mirrored; probe v31 ran seed 2 unmirrored
MIRROR = ("--mirror",)
LIFTS, MOVED = 0.79, 0.90  # all 60 scenes' held-out and moved-start that count as a lift
SHIPS = probe_v31.SHIPS  # fresh held-out that would replace the shipped policy


def run_probe(out: Path, s: Scale, workers: int, seeds: tuple[int, ...] = SEEDS) -> None:
    probe_v31.run_seeds(out, s, workers, seeds, BC_ARM, DAGGER, MIRROR, retrain=MIRROR)


def all_scenes(parts: dict, arm: str, s: Scale) -> dict[str, float]:
    """`arm`'s success on the seen and fresh scenes together, per row: the parts weighted
    by their scene counts."""
    seen, fresh = (parts[f"{arm} ({k})"]["rows"] for k in ("seen", "fresh"))
    n = probe_v19.seen(s), probe_v19.episodes(s) - probe_v19.seen(s)
    return {row: (n[0] * seen[row]["success_rate"] + n[1] * fresh[row]["success_rate"]) / sum(n)
            for row in seen if row in fresh}  # fmt: skip


def held(rates: dict[str, float]) -> float:
    return heldout_mean({row: {"success_rate": x} for row, x in rates.items()})


def seed_lines(docs: Path, s: Scale, mine: dict[str, float]) -> list[str]:
    """Round 1's held-out mean on the seen scenes, seed by seed, mirrored and not."""
    v25 = read_json(docs / "probe_v25.json").get("heldout_by_seed", {}).get("dagger-v25-it2", {})
    v26 = read_json(docs / "probe_v26.json").get("heldout_by_seed", {})
    v31 = read_json(docs / "probe_v31.json").get("heldout", {})
    plain = {**v25, **{k.split("-s")[-1].split(" ")[0]: x for k, x in v31.items()
                       if k.endswith("(seen)")}}  # fmt: skip
    mirrored = {**v26.get("dagger-mirror-it2", {}), **mine}
    seeds = sorted(set(plain) | set(mirrored))
    lines = [f"Round 1's held-out mean on the {probe_v19.seen(s)} seen scenes per row, seed by "
             "seed (channels-last; unmirrored: probes v25 and v31; mirrored: probe v26 and "
             "here):", ""]  # fmt: skip
    for name, m in (("unmirrored", plain), ("mirrored", mirrored)):
        got = [m[k] for k in seeds if k in m]
        lines.append(f"- {name}: " + ", ".join(f"seed {k} {m[k]:.0%}" for k in seeds if k in m)
                     + (f"; mean {sum(got) / len(got):.0%}" if got else ""))  # fmt: skip
    bc = v26.get("bc-mirror", {})
    if bc:
        lines.append("- BC alone, mirrored (probe v26): "
                     + ", ".join(f"seed {k} {x:.0%}" for k, x in sorted(bc.items())))  # fmt: skip
    return lines + [""]


def precisions(out: Path) -> list[str]:
    """The precisions that this probe's training runs recorded (BC's metrics rows)."""
    found = set()
    for f in out.glob(f"{DAGGER}-s*/**/metrics.jsonl"):
        found |= {r["precision"] for r in read_metrics(f.parent) if "precision" in r}
    return sorted(found)


def write_probe(out: Path, docs: Path, s: Scale) -> Path:
    arm = probe_v31.dagger_arm(s, DAGGER)
    mine = {k: p for k, p in probe_v28.split(out, s, arm).items() if k.startswith(f"{arm}-s")}
    v31 = read_json(docs / "probe_v31.json").get("arms", {})
    parts = v31 | mine
    lines = [
        "# Probe v32: the shipped recipe, mirrored, on a third seed",
        "",
        "Written by `python -m experiments.probe_v32` from a real run on a 2-core CPU.",
        "",
        f"`{arm}` is the shipped recipe (probe v10's BC, then the shipped policy's DAgger "
        "round 1) trained with `--mirror` in BC and in DAgger's retraining, on seed 2. "
        f"Beside it, probe v31's `{probe_v31.dagger_arm(s)}`: the same recipe, seed and scenes "
        f"unmirrored. Round 1 flies the first {probe_v19.episodes(s)} scenes of every suite "
        f"row: `(seen)` pools the first {probe_v19.seen(s)}, `(fresh)` the others; the "
        "straight line and the shipped policy are probe v19's, on the same scenes. Success "
        "(Wilson 95% interval). **Bold**: better than the obstacle-blind line on the same "
        "scenes; *(≤ straight)*: not.",
        "",
        *probe_v19.beside(parts, read_json(docs / "probe_v19.json").get("arms", {})),
    ]
    data: dict = {"arms": mine, "lifts_at": LIFTS, "moved_at": MOVED, "ships_at": SHIPS}
    data["precision"] = precisions(out)
    if data["precision"]:
        lines += [f"DAgger's retraining here ran in {', '.join(data['precision'])} (`--precision "
                  "auto` on this machine, which has AVX512-BF16); probe v31 ran on a machine "
                  "with AVX2 only, in fp32. So the two arms differ in precision as well as in "
                  "mirroring.", ""]  # fmt: skip
    data["heldout"] = {k: heldout_mean(p["rows"]) for k, p in mine.items()}
    seen = {k.split("-s")[-1].split(" ")[0]: x for k, x in data["heldout"].items()
            if k.endswith("(seen)")}  # fmt: skip
    lines += seed_lines(docs, s, seen)
    plain_bc = read_json(docs / "probe_v31.json").get("bc_heldout", {})
    for k, p in probe_v28.split(out, s, BC_ARM).items():
        if k.startswith(f"{BC_ARM}-s") and k.endswith("(seen)"):
            before = plain_bc.get(k.replace(BC_ARM, probe_v31.BC_ARM))
            lines += [f"BC alone (`{k.split(' ')[0]}`, the seen scenes): held-out "
                      f"{heldout_mean(p['rows']):.0%}"
                      + (f" (unmirrored, probe v31: {before:.0%})." if before else ".")
                      , ""]  # fmt: skip
    verdicts = {}
    for key in sorted({k.split(" ")[0] for k in mine}):
        if f"{key} (fresh)" not in mine:
            continue
        rates, base = all_scenes(mine, key, s), all_scenes(v31, f"{probe_v31.dagger_arm(s)}-s2", s)
        fresh = mine[f"{key} (fresh)"]["rows"]
        lift = held(rates) >= LIFTS and rates["moved-start"] >= MOVED
        ships = heldout_mean(fresh) >= SHIPS and fresh["moved-start"]["success_rate"] >= MOVED
        verdicts[key] = {"all_heldout": held(rates), "all_moved": rates["moved-start"],
                         "lift": lift, "replaces": ships}  # fmt: skip
        lines.append(
            f"On all {probe_v19.episodes(s)} scenes per row `{key}` flies {held(rates):.0%} "
            f"held-out and {rates['moved-start']:.0%} moved-start (unmirrored: "
            f"{held(base):.0%} and {base['moved-start']:.0%}); walls {rates['heldout/walls']:.0%} "
            f"({base['heldout/walls']:.0%}). The rule set before the run asks {LIFTS:.0%} and "
            f"{MOVED:.0%}: " + ("mirroring is a lift on this seed." if lift else
                                "mirroring is not a lift on this seed.")
            + f" On the fresh scenes it flies {heldout_mean(fresh):.0%} held-out and "
            f"{fresh['moved-start']['success_rate']:.0%} moved-start; replacing the shipped "
            f"policy asks {SHIPS:.0%} and {MOVED:.0%}: "
            + ("it would replace it." if ships else "it does not replace it.")
        )  # fmt: skip
    data["verdict"] = verdicts
    data["minutes"] = compute_spent(out)
    if data["minutes"]:
        lines += ["", minutes_line(data["minutes"], "Wall-clock minutes on 2 cores")]
    return write_probe_docs(docs, "probe_v32", lines, data)


def main() -> None:
    probe_main(__doc__, run_probe, write_probe, ROOT / "out" / "probe-v32", seeds=SEEDS)


if __name__ == "__main__":
    main()
