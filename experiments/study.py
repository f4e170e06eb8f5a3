"""Results study v2: does a vision policy trained on consistent expert labels, with DAgger,
avoid obstacles it has never seen, and beat an obstacle-blind straight line?

Arms (keys of docs/results.json -> pooled):
  straight  obstacle-blind: full speed at the goal
  expert    the OMPL plan follower (the labels' source; the ceiling)
  bc        BC on DART demos from `columns` + `cylinders` (the widened training family)
  dagger    bc + DAgger (the learner flies on new `cylinders` scenes, the expert relabels)

Every stage is a `toolkit` command and every command resumes, so rerunning after a kill
continues where it stopped; an evaluation that finished is kept.

    python -m experiments.study              # the study (about an hour on 2 cores)
    python -m experiments.study --scale smoke  # minutes: the plumbing only
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SUITES = ("train", "heldout", "moved-start")


@dataclass(frozen=True)
class Scale:
    demos_per_family: int = 100
    noise: float = 0.15
    bc_steps: int = 3000
    dagger_iterations: int = 2
    dagger_episodes: int = 30
    dagger_steps: int = 1000
    eval_episodes: int = 20
    seeds: tuple[int, ...] = (0, 1)
    lr: float = 3e-4
    schedule: str = "constant"


SCALES = {
    "full": Scale(),
    "smoke": Scale(4, 0.15, 20, 1, 2, 10, 1, (0,)),
}


def toolkit(*args: str) -> None:
    cmd = [str(Path(sys.executable).parent / "toolkit"), *args]
    print("+", " ".join(cmd), flush=True)
    subprocess.run(cmd, check=True, cwd=ROOT)


def run_study(out: Path, s: Scale, workers: int) -> None:
    w = ["--workers", str(workers)]
    demos = out / "demos"
    if not (demos / "meta" / "info.json").exists():
        parts = []
        for family in ("columns", "cylinders"):
            part = out / f"demos-{family}"
            toolkit("collect", "--family", family, "--episodes", str(s.demos_per_family),
                    "--out", str(part), "--action-noise", str(s.noise), *w)  # fmt: skip
            parts.append(str(part))
        toolkit("dataset", "merge", str(demos), *parts)
    train = ["--lr", str(s.lr), "--schedule", s.schedule]
    runs = {"straight": ["straight"], "expert": ["expert"], "bc": [], "dagger": []}
    for seed in s.seeds:
        bc, dg = out / f"bc-s{seed}", out / f"dagger-s{seed}"
        toolkit("pretrain", "--dataset", str(demos), "--out", str(bc),
                "--steps", str(s.bc_steps), "--seed", str(seed), *train)  # fmt: skip
        # Study v2's retraining recipe, spelled out (DaggerConfig's defaults changed since).
        toolkit("dagger", "--init", str(bc), "--dataset", str(demos), "--out", str(dg),
                "--iterations", str(s.dagger_iterations), "--episodes", str(s.dagger_episodes),
                "--steps", str(s.dagger_steps), "--family", "cylinders", "--eval-episodes", "0",
                "--seed", str(seed), "--keep", "best", *train, *w)  # fmt: skip
        runs["bc"].append(str(bc))
        runs["dagger"].append(str(dg))
    # The per-iteration curve: every DAgger iteration's policy on the held-out suite
    # (iteration 0 is the BC arm, the last is the dagger arm).
    curve = {f"dagger-it{i}": [] for i in range(1, s.dagger_iterations)}
    for seed in s.seeds:
        for i in range(1, s.dagger_iterations):
            curve[f"dagger-it{i}"].append(str(out / f"dagger-s{seed}" / f"iter-{i}" / "policy"))
    for arm, policies in [*runs.items(), *curve.items()]:
        for k, policy in enumerate(policies):
            for suite in SUITES if arm in runs else ("heldout",):
                where = out / "eval" / f"{arm}-{k}" / suite
                if (where / "results.json").exists():
                    continue
                toolkit("eval", "--policy", policy, "--suite", suite, "--episodes",
                        str(s.eval_episodes), "--out", str(where), "--no-videos", *w)  # fmt: skip


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--scale", choices=tuple(SCALES), default="full")
    p.add_argument("--out", type=Path, default=None)
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--docs", type=Path, default=ROOT / "docs")
    args = p.parse_args()
    os.environ.setdefault("MUJOCO_GL", "egl")
    os.environ.setdefault("HF_HUB_OFFLINE", "1")
    out = args.out or ROOT / "out" / f"study-{args.scale}"
    run_study(out, SCALES[args.scale], args.workers)
    from experiments.results import write_results

    print(f"wrote {write_results(out, args.docs, SCALES[args.scale])}")


if __name__ == "__main__":
    main()
