"""Results study v3: does a vision policy trained on consistent expert labels, with DAgger,
avoid obstacles it has never seen, and beat an obstacle-blind straight line?

Arms (keys of docs/results.json -> pooled):
  straight  obstacle-blind: full speed at the goal
  expert    the OMPL plan follower (the labels' source; the ceiling)
  bc        BC on DART demos from `columns` + `cylinders` (the widened training family)
  dagger    bc + DAgger (the learner flies on new `cylinders` scenes, the expert relabels)
  shipped   the policy in models/ (evaluated as it is, like `straight`)

The expert's labels are velocity-free (`--velocity-gain 0`): with the velocity term the
learner copies its own velocity and DAgger collapses (docs/probe_v4.md). DAgger runs in
rounds, each a `toolkit dagger --init` on the previous round's policy and aggregate with a
wider fallback radius; the curve is evaluated after every round.

Every stage is a `toolkit` command and every command resumes, so rerunning after a kill
continues where it stopped; an evaluation that finished is kept.

    python -m experiments.study              # the study (about an hour per seed, 2 cores)
    python -m experiments.study --scale smoke  # minutes: the plumbing only
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
from dataclasses import dataclass, replace
from itertools import accumulate
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SUITES = ("train", "heldout", "moved-start")
SHIPPED = ROOT / "models" / "uav-cnn-gru-cylinders"


@dataclass(frozen=True)
class Round:
    """One `toolkit dagger` call: iterations, metres of fallback radius per iteration, and
    retraining updates per iteration."""

    iterations: int
    fallback_step: float
    steps: int


@dataclass(frozen=True)
class Scale:
    demos_per_family: int = 100
    noise: float = 0.15
    velocity_gain: float = 0.0
    bc_steps: int = 3000
    bc_lr: float = 3e-4
    rounds: tuple[Round, ...] = (Round(2, 1.0, 1000), Round(2, 1.5, 1000), Round(2, 3.0, 1500))
    dagger_episodes: int = 30
    dagger_lr: float = 1e-4
    eval_episodes: int = 20
    seeds: tuple[int, ...] = (0, 1, 2)

    def round_ends(self) -> list[int]:
        """The cumulative DAgger iteration at the end of each round."""
        return list(accumulate(r.iterations for r in self.rounds))


SCALES = {
    "full": Scale(),
    "smoke": Scale(
        demos_per_family=4,
        bc_steps=20,
        rounds=(Round(1, 1.0, 10), Round(1, 2.0, 10)),
        dagger_episodes=2,
        eval_episodes=1,
        seeds=(0,),
    ),
}


def toolkit(*args: str) -> None:
    cmd = [str(Path(sys.executable).parent / "toolkit"), *args]
    print("+", " ".join(cmd), flush=True)
    subprocess.run(cmd, check=True, cwd=ROOT)


def dagger_rounds(out: Path, bc: Path, demos: Path, s: Scale, seed: int, w: list[str]) -> Path:
    """Chain the rounds; returns the last round's run (its weights are the dagger arm)."""
    policy, data = bc, demos
    for k, r in enumerate(s.rounds, start=1):
        run = out / f"dagger-s{seed}-r{k}"
        toolkit("dagger", "--init", str(policy), "--dataset", str(data), "--out", str(run),
                "--iterations", str(r.iterations), "--episodes", str(s.dagger_episodes),
                "--fallback-step", str(r.fallback_step), "--steps", str(r.steps),
                "--lr", str(s.dagger_lr), "--schedule", "cosine", "--keep", "last",
                "--velocity-gain", str(s.velocity_gain), "--family", "cylinders",
                "--eval-episodes", "0", "--seed", str(seed + 10 * (k - 1)), *w)  # fmt: skip
        policy, data = run, run / f"iter-{r.iterations}" / "aggregate"
    return policy


def run_study(out: Path, s: Scale, workers: int) -> None:
    w = ["--workers", str(workers)]
    demos = out / "demos"
    if not (demos / "meta" / "info.json").exists():
        parts = []
        for family in ("columns", "cylinders"):
            part = out / f"demos-{family}"
            toolkit("collect", "--family", family, "--episodes", str(s.demos_per_family),
                    "--out", str(part), "--action-noise", str(s.noise),
                    "--velocity-gain", str(s.velocity_gain), *w)  # fmt: skip
            parts.append(str(part))
        toolkit("dataset", "merge", str(demos), *parts)
    evaluate(out, "straight", 0, "straight", SUITES, s, w)
    evaluate(out, "expert", 0, "expert", SUITES, s, w)
    evaluate(out, "shipped", 0, str(SHIPPED), SUITES, s, w)
    # Seed by seed, each evaluated as soon as it is trained, so a stopped study has whole
    # seeds. The curve: each round's policy but the last (that is the dagger arm; iteration
    # 0 is the BC arm), on the held-out suite.
    for seed in s.seeds:
        bc = out / f"bc-s{seed}"
        toolkit("pretrain", "--dataset", str(demos), "--out", str(bc), "--steps",
                str(s.bc_steps), "--seed", str(seed), "--lr", str(s.bc_lr),
                "--schedule", "cosine")  # fmt: skip
        dagger = dagger_rounds(out, bc, demos, s, seed, w)
        evaluate(out, "bc", seed, str(bc), SUITES, s, w)
        evaluate(out, "dagger", seed, str(dagger), SUITES, s, w)
        for r, n in enumerate(s.round_ends()[:-1], start=1):
            evaluate(
                out, f"dagger-it{n}", seed, str(out / f"dagger-s{seed}-r{r}"), ("heldout",), s, w
            )


def evaluate(
    out: Path, arm: str, seed: int, policy: str, suites: tuple[str, ...], s: Scale, w: list[str]
) -> None:
    for suite in suites:
        where = out / "eval" / f"{arm}-{seed}" / suite
        if not (where / "results.json").exists():
            toolkit("eval", "--policy", policy, "--suite", suite, "--episodes",
                    str(s.eval_episodes), "--out", str(where), "--no-videos", *w)  # fmt: skip


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--scale", choices=tuple(SCALES), default="full")
    p.add_argument("--out", type=Path, default=None)
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--docs", type=Path, default=ROOT / "docs")
    p.add_argument("--seeds", type=int, nargs="+", default=None, help="default: the scale's")
    args = p.parse_args()
    os.environ.setdefault("MUJOCO_GL", "egl")
    os.environ.setdefault("HF_HUB_OFFLINE", "1")
    out = args.out or ROOT / "out" / f"study-{args.scale}"
    scale = SCALES[args.scale]
    if args.seeds is not None:
        scale = replace(scale, seeds=tuple(args.seeds))
    run_study(out, scale, args.workers)
    from experiments.results import write_results

    print(f"wrote {write_results(out, args.docs, scale)}")


if __name__ == "__main__":
    main()
