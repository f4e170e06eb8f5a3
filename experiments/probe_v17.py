"""Probe v17 (issue 13): is DAgger round 1's swing a retraining step that is too large?
Across probes v11-v16 the shipped policy's DAgger round 1 (2 iterations of 30 learner
flights on `cylinders`, 1000 updates each at a cosine rate from 1e-4, keeping the last
weights) moved held-out success by -30 to +8 points from BCs of about the same quality:
+7 from probe v14's `bc-wide-aug` (61% -> 68%), -5 from probe v16's `bc-depthaux` seed 0
(67% -> 62%). Each iteration restarts Adam at 1e-4 on weights that BC's cosine had brought
to a rate near 0, a re-warming that can undo what BC fit. Here the round is rerun from both
BCs with a smaller step, one change at a time:

  dagger-gentle-aug       the round at a third of the rate (3e-5) from probe v14's
                          `bc-wide-aug` (seed 0), the BC the round helped
  dagger-gentle-depthaux  the same from probe v16's `bc-depthaux` seed 0, the BC it hurt
                          (retrained here: the same command, demos and seed)
  dagger-short-depthaux   the round's rate with half the updates (500 per iteration)
                          from `bc-depthaux` seed 0
  dagger-short-aug        the same from `bc-wide-aug`: added after dagger-short-depthaux's
                          result, to put that result to the rule below
  dagger-rerun-depthaux   the default round itself from the retrained `bc-depthaux`: its
                          gap to probe v16's run is the round's run-to-run noise (added
                          after the four variants' results)

The learner flights' scenes, the fallback radii, the relabelling expert (0.35 m) and the
suite scenes are the shipped policy's, so probes v14 and v16's round-1 arms (and their
BCs) are the references on the same scenes. Decided before the results: a variant counts
as better only if it beats the default round from both BCs.

    python -m experiments.probe_v17   # about 120 min on 2 cores; it resumes
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace
from pathlib import Path

from experiments import probe_v10, probe_v12, probe_v13, probe_v14, probe_v16
from experiments.probe_v7 import SEED
from experiments.probe_v10 import wide_steps
from experiments.probes import probe_main
from experiments.results import heldout_by_seed, probe_table, read_json, write_probe_docs
from experiments.study import ROOT, SUITES, Scale, dagger_rounds, evaluate
from experiments.study import pretrain as run_pretrain

GENTLE_LR = 3e-5  # a third of Scale.dagger_lr: not tuned


def default(s: Scale) -> Scale:
    """The shipped policy's round 1 and its relabelling expert."""
    return probe_v12.chain_scale(s, (probe_v13.round_one(s),))


def gentle(s: Scale) -> Scale:
    return replace(default(s), dagger_lr=GENTLE_LR)


def short(s: Scale) -> Scale:
    return replace(default(s), rounds=(replace(probe_v13.round_one(s), steps=short_steps(s)),))


# Each variant -> the BC arm it starts from and its chain, in the order they run
VARIANTS: dict[str, tuple[str, Callable[[Scale], Scale]]] = {
    "dagger-gentle-aug": (probe_v14.BC_ARM, gentle),
    "dagger-gentle-depthaux": (probe_v16.BC_ARM, gentle),
    "dagger-short-depthaux": (probe_v16.BC_ARM, short),
    "dagger-short-aug": (probe_v14.BC_ARM, short),
    "dagger-rerun-depthaux": (probe_v16.BC_ARM, default),  # probe v16's round, run again
}
# Each BC's default round 1, as probes v14 and v16 evaluated it
DEFAULT_ROUND = {probe_v14.BC_ARM: ("v14", "dagger-aug-it2"),
                 probe_v16.BC_ARM: ("v16", "dagger-depthaux-it2")}  # fmt: skip


def run_probe(out: Path, s: Scale, workers: int) -> None:
    w = ["--workers", str(workers)]
    demos = probe_v13.wide_demos(out, s, w)
    evaluate(out, "straight", SEED, "straight", SUITES, s, workers)
    recipe = replace(s, bc_steps=wide_steps(s), bc_schedule="cosine")
    bcs = {probe_v14.BC_ARM: run_pretrain(out, out / f"{probe_v14.BC_ARM}-s{SEED}", demos,
                                          recipe, SEED, "--augment")}  # fmt: skip
    for name, (bc_arm, chain) in VARIANTS.items():
        if bc_arm not in bcs:  # probe v16's BC, after the round from probe v14's
            depth = probe_v13.wide_demos(out, s, w, image="depth")
            aux = ("--depth-aux", str(depth), "--depth-weight", str(probe_v16.WEIGHT))
            bcs[bc_arm] = run_pretrain(out, out / f"{bc_arm}-s{SEED}", demos, recipe, SEED, *aux)
        run = dagger_rounds(out, bcs[bc_arm], demos, chain(s), SEED, w, name=name)
        evaluate(out, arm(s, name), SEED, str(run), SUITES, s, workers)


def short_steps(s: Scale) -> int:
    return max(1, probe_v13.round_one(s).steps // 2)


def arm(s: Scale, name: str) -> str:
    return f"{name}-it{s.rounds[0].iterations}"


def variants(s: Scale) -> dict[str, str]:
    """Each variant's evaluation arm -> the BC arm it started from."""
    return {arm(s, name): bc for name, (bc, _) in VARIANTS.items()}


def write_probe(out: Path, docs: Path, s: Scale) -> Path:
    arms, table = probe_table(out, ("straight", *variants(s)))
    straight = arms["straight"]["rows"]
    earlier = {v: read_json(docs / f"probe_{v}.json") for v in ("v14", "v16")}
    r = probe_v13.round_one(s)
    lines = [
        "# Probe v17: a smaller DAgger retraining step",
        "",
        "Written by `python -m experiments.probe_v17` from a real run on a 2-core CPU.",
        "",
        f"Every arm is the shipped policy's DAgger round 1 ({r.iterations} iterations of "
        f"{s.dagger_episodes} learner flights on `cylinders`, +{r.fallback_step:g} m of "
        f"fallback radius per iteration, relabelled by the {probe_v10.WIDE} m expert, probe "
        f"v11's seed-{SEED} scenes, a cosine rate, the last weights kept) with one change or none: "
        f"`-gentle-` starts the rate at {GENTLE_LR:g} instead of {s.dagger_lr:g}; `-short-` "
        f"keeps {s.dagger_lr:g} and runs {short_steps(s)} updates per iteration "
        f"instead of {r.steps}; `-rerun-` changes nothing (probe v16's round run again, so "
        "its gap to probe v16's is run-to-run noise). `-aug` starts from probe v14's "
        f"`{probe_v14.BC_ARM}` (seed {SEED}), `-depthaux` from probe v16's "
        f"`{probe_v16.BC_ARM}` seed {SEED}, retrained here by the same command. "
        f"Success, seed {SEED}, {s.eval_episodes} episodes per row "
        "(Wilson 95% interval). **Bold**: better than the obstacle-blind line on that row; "
        "*(≤ straight)*: not.",
        "",
        *table,
    ]
    for bc, (v, default) in DEFAULT_ROUND.items():
        lines += probe_v10.reference(
            earlier[v], straight, default, f"the default round from `{bc}`", source=v
        )
    lines += ["", "Held-out success (mean of rows) against the same BC and its default round "
              "(probes v14 and v16, the same scenes):", ""]  # fmt: skip
    held = {}
    for a, bc in variants(s).items():
        x = heldout_by_seed(out, a).get(SEED)
        if x is None:
            continue
        held[a] = x
        v, default = DEFAULT_ROUND[bc]
        ref = {k: heldout_by(earlier[v], k) for k in (bc, default)}
        lines.append(f"- {a}: {100 * x:.0f}%; `{bc}` {pct(ref[bc])}, its default round "
                     f"`{default}` {pct(ref[default])}")  # fmt: skip
    lines += bc_check(out, docs)
    for name in VARIANTS:
        more, _ = probe_v13.chain_lines(out, docs, name, {})
        lines += more[:2] if more[1].startswith(f"`{name}`") else []  # its flights, if any
    tail, minutes = probe_v13.chain_lines(out, docs, "", arms, seeds=())  # no flight lines
    lines += tail
    data = {"arms": arms, "heldout": held, "gentle_lr": GENTLE_LR, "minutes": minutes}
    return write_probe_docs(docs, "probe_v17", lines, data)


def heldout_by(earlier: dict, a: str) -> float | None:
    """A seed-0 arm's held-out mean of rows as an earlier probe recorded it."""
    seeds = earlier.get("heldout_by_seed", {}).get(a)
    if seeds is not None:
        return seeds.get(str(SEED))
    return earlier.get("heldout", {}).get(a)


def pct(x: float | None) -> str:
    return "?" if x is None else f"{100 * x:.0f}%"


def bc_check(out: Path, docs: Path) -> list[str]:
    """Whether the retrained BC is probe v16's: the same best validation loss and step."""
    loss = probe_v13.val_losses(out / f"{probe_v16.BC_ARM}-s{SEED}")
    old = read_json(docs / "probe_v16.json").get("losses", {}).get(probe_v16.BC_ARM, {})
    old = old.get(str(SEED))
    if not loss or not old:
        return []
    same = (loss["best_step"], round(loss["best_val_loss"], 6)) == (
        old["best_step"], round(old["best_val_loss"], 6))  # fmt: skip
    return ["", f"The retrained `{probe_v16.BC_ARM}` seed {SEED}: best validation loss "
            f"{loss['best_val_loss']:.6f} at step {loss['best_step']} (probe v16: "
            f"{old['best_val_loss']:.6f} at step {old['best_step']}; ran to step "
            f"{loss['last_step']} in {loss['minutes']:g} min), "
            + ("the same run to six decimals." if same else "not the same run: its "
               "default round is not this BC's.")]  # fmt: skip


def main() -> None:
    probe_main(__doc__, run_probe, write_probe, ROOT / "out" / "probe-v17")


if __name__ == "__main__":
    main()
