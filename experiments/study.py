"""Results study v6 (`make results`): does a vision policy trained on consistent expert
labels, with DAgger, avoid obstacles it has never seen, and beat an obstacle-blind straight
line? Its default scale (`v6`) is the recipe shipped since probe v34 (800 DART demo
flights, BC over 24000 steps, one DAgger round) with every arm; `v5` (`make results-v5`) is
the same on a quarter of the demos and BC over 6000 steps, the previous shipped policy's
recipe (probes v10 and v11); `v4` is study v4's (v5's recipe with `bc-narrow`, no fence);
`full` is study v3's, the recipe of probe v3, which the probes change one thing of. The
default scale writes docs/results.md; the others their own docs/results-v5.md,
results-v4.md and results-v3.md.

Arms (keys of docs/results.json -> pooled):
  straight  obstacle-blind: full speed at the goal
  expert    the OMPL plan follower (the labels' source; the ceiling)
  bc        BC on DART demos from `columns` + `cylinders` (the widened training family)
  dagger    bc + DAgger (the learner flies on new `cylinders` scenes, the expert relabels)
  ours      dagger -> critic warm-start -> DDPG fine-tune with the paper's reward, held
            near the dagger policy (TD3+BC term on demos, anchor term on every state)
  fenced    dagger inside `toolkit fence` (the scale's `fence`: margin, rate), so it
            cannot leave the flight volume
  shipped   the policy in models/ (evaluated as it is, like `straight`)
  bc-narrow ablation (ablation_seeds, with `narrow_ablation`): bc on as many flights of
            upright `columns` only
  scratch   ablation (ablation_seeds): the paper's DDPG from random init, fine-tuning's steps
  nogru     ablation (chain_ablation_seeds): bc + DAgger as `dagger`, frames as channels
            instead of the GRU
  depth     ablation (chain_ablation_seeds): bc + DAgger as `dagger`, on inverse-depth
            frames of the same flights

The expert's labels are velocity-free (`--velocity-gain 0`): with the velocity term the
learner copies its own velocity and DAgger collapses (docs/probe_v4.md). DAgger runs in
rounds, each a `toolkit dagger --init` on the previous round's policy and aggregate with a
wider fallback radius; the curve is evaluated after every round.

Every training stage is a `toolkit` command and every command resumes, so rerunning after a
kill continues where it stopped; an evaluation that finished is kept. Each finished unit
(an arm's evaluations on one seed, with the metrics the tables read) is also kept in
docs/study-SCALE/ (`records`), so the study resumes on a fresh machine from the committed
docs and trains only the units not yet there. Evaluations run in this process (what
`toolkit eval` runs, without a fresh interpreter per suite).

    python -m experiments.study  # v6, the shipped recipe: 50-60 min per seed (2 cores)
    python -m experiments.study --docs-only  # docs/results.md from the records
    python -m experiments.study --scale v5  # about 35 min per seed, 20-25 per ablation
    python -m experiments.study --scale full  # study v3: about 70 min per seed
    python -m experiments.study --scale smoke  # minutes: the plumbing only
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
from dataclasses import dataclass, replace
from functools import cache
from itertools import accumulate
from pathlib import Path

from experiments import records
from experiments.compute_log import finished, timed
from experiments.records import Evals
from toolkit.sim.drone import FENCE_MARGIN, FENCE_RATE, PLAN_MARGIN

ROOT = Path(__file__).resolve().parents[1]
SUITES = ("train", "heldout", "moved-start")
SHIPPED = ROOT / "models" / "uav-cnn-gru-cylinders"


@dataclass(frozen=True)
class Round:
    """One `toolkit dagger` call: iterations, metres of fallback radius per iteration,
    retraining updates per iteration, and the learner's training family (None: the chain's)."""

    iterations: int
    fallback_step: float
    steps: int
    family: str | None = None


@dataclass(frozen=True)
class Scale:
    demos_per_family: int = 100
    demo_parts: int = 1  # collect seeds per family, demos_per_family flights each
    noise: float = 0.15
    velocity_gain: float = 0.0
    expert_margin: float = PLAN_MARGIN  # m; toolkit's default
    expert_slow: float = 0.0  # m; the expert slows nearer obstacles than this (0: never)
    bc_steps: int = 3000
    bc_lr: float = 3e-4
    bc_schedule: str = "cosine"  # warm-up, then decay to 0 at bc_steps; or "constant"
    rounds: tuple[Round, ...] = (Round(2, 1.0, 1000), Round(2, 1.5, 1000), Round(2, 3.0, 1500))
    dagger_episodes: int = 30
    dagger_lr: float = 1e-4
    eval_episodes: int = 20
    max_episode_steps: int = 300  # evaluations' and fine-tuning's episode cap
    warmstart_steps: int = 1000
    finetune_env_steps: int = 3000
    finetune_batch_size: int = 64
    finetune_bc_weight: float = 0.4  # TD3+BC's alpha 2.5: keeps the actor near the demos
    finetune_anchor_weight: float = 10.0  # ... and near the DAgger policy where it flies
    finetune_eval_every: int = 1000
    finetune_eval_episodes: int = 20  # on held-out boxes: fine-tuning's dip
    seeds: tuple[int, ...] = (0, 1, 2)
    ablation_seeds: tuple[int, ...] = (0,)
    chain_ablation_seeds: tuple[int, ...] | None = None  # nogru and depth; None: `seeds`
    narrow_ablation: bool = True  # bc-narrow on ablation_seeds
    fence: tuple[float, float] | None = None  # (margin m, rate 1/s): the `fenced` arm

    def round_ends(self) -> list[int]:
        """The cumulative DAgger iteration at the end of each round."""
        return list(accumulate(r.iterations for r in self.rounds))


# Study v4 runs the shipped policy's recipe (probes v10 and v11): the 0.35 m expert, BC at
# 6000 steps, one DAgger round; the GRU and image ablations on one seed, to fit a session.
V4 = Scale(
    expert_margin=0.35,
    bc_steps=6000,
    rounds=(Round(2, 1.0, 1000),),
    chain_ablation_seeds=(0,),
)
# Study v5 runs v4's recipe on the code whose rollouts act on one torch thread, adds the
# `fenced` arm (each seed's dagger policy inside `toolkit fence`'s defaults, probe v33), and
# leaves out bc-narrow (study v4 measured it), to come nearer the 150 minutes.
V5 = replace(V4, narrow_ablation=False, fence=(FENCE_MARGIN, FENCE_RATE))
# Study v6 runs the policy shipped since probe v34: v5's recipe on four times the demos (400
# `columns` + 400 `cylinders` flights, collect seeds 0-3) and BC scheduled over 24000 steps
# (about the same epochs; early stopping ends it near 12000). Probe v35 flew it on seeds 1-2.
V6 = replace(V5, demo_parts=4, bc_steps=24000)
SCALES = {
    "full": Scale(),  # study v3's (probe v3's recipe); the probes change one thing of it
    "v4": V4,
    "v5": V5,
    "v6": V6,
    "smoke": Scale(
        demos_per_family=2,
        bc_steps=20,
        rounds=(Round(1, 1.0, 10), Round(1, 2.0, 10)),
        dagger_episodes=2,
        eval_episodes=1,
        max_episode_steps=40,
        warmstart_steps=10,
        finetune_env_steps=30,
        finetune_eval_every=15,
        finetune_eval_episodes=1,
        seeds=(0,),
        fence=(FENCE_MARGIN, FENCE_RATE),
    ),
}


def toolkit(out: Path, *args: str) -> None:
    """Run one `toolkit` command, logging its wall time; one that finished with the same
    arguments, its output still there, is not started again (each command resumes by
    itself too, but a fresh interpreter per stage makes a rerun slow)."""
    cmd = [str(Path(sys.executable).parent / "toolkit"), *args]
    where = args[args.index("--out") + 1] if "--out" in args else None
    if args in finished(out) and (where is None or Path(where).exists()):
        print(f"= done: toolkit {args[0]} {where or ''}", flush=True)
        return
    print("+", " ".join(cmd), flush=True)
    with timed(out, args[0], where, args=list(args)):
        subprocess.run(cmd, check=True, cwd=ROOT)


def dagger_rounds(
    out: Path,
    bc: Path,
    demos: Path,
    s: Scale,
    seed: int,
    w: list[str],
    name: str = "dagger",
    family: str = "cylinders",
    first: int = 1,
    extra: tuple[str, ...] = (),
) -> Path:
    """Chain the rounds, the learner flying new `family` scenes; returns the last round's
    run (its weights are the arm's). `first` numbers the first round (a chain that goes on
    from an earlier round's policy), which names its run and seeds its scenes. `extra`
    joins each round's command (retraining flags)."""
    policy, data = bc, demos
    for k, r in enumerate(s.rounds, start=first):
        run = out / f"{name}-s{seed}-r{k}"
        toolkit(out, "dagger", "--init", str(policy), "--dataset", str(data), "--out", str(run),
                "--iterations", str(r.iterations), "--episodes", str(s.dagger_episodes),
                "--fallback-step", str(r.fallback_step), "--steps", str(r.steps),
                "--lr", str(s.dagger_lr), "--schedule", "cosine", "--keep", "last",
                "--velocity-gain", str(s.velocity_gain), *expert_flags(s),
                "--family", r.family or family, "--eval-episodes", "0",
                "--seed", str(seed + 10 * (k - 1)), *w, *extra)  # fmt: skip
        policy, data = run, run / f"iter-{r.iterations}" / "aggregate"
    return policy


def margin_flag(s: Scale) -> list[str]:
    """The expert's margin flag where it is not the default, so the commands of runs made
    before it existed stay the same (and resume)."""
    return (
        [] if s.expert_margin == Scale.expert_margin else ["--expert-margin", str(s.expert_margin)]
    )


def expert_flags(s: Scale) -> list[str]:
    """The demos' and relabels' expert: `margin_flag`, and its slowing where it slows."""
    return margin_flag(s) + (["--expert-slow", str(s.expert_slow)] if s.expert_slow else [])


def online_flags(s: Scale, seed: int) -> list[str]:
    """DDPG with the paper's reward on `cylinders`, evaluated on held-out boxes as it goes."""
    return ["--env-steps", str(s.finetune_env_steps), "--family", "cylinders",
            "--eval-family", "boxes", "--eval-every", str(s.finetune_eval_every),
            "--eval-episodes", str(s.finetune_eval_episodes), "--seed", str(seed),
            "--batch-size", str(s.finetune_batch_size),
            "--max-episode-steps", str(s.max_episode_steps)]  # fmt: skip


def fine_tune(out: Path, dagger: Path, demos: Path, s: Scale, seed: int, prefix: str = "") -> Path:
    """The `ours` arm: warm-start a critic on the demos under the DAgger policy, then DDPG
    (runs PREFIXwarmstart-sSEED and PREFIXours-sSEED)."""
    ws, ft = out / f"{prefix}warmstart-s{seed}", out / f"{prefix}ours-s{seed}"
    toolkit(out, "warmstart", "--dataset", str(demos), "--init", str(dagger), "--out", str(ws),
            "--steps", str(s.warmstart_steps), "--seed", str(seed))  # fmt: skip
    toolkit(out, "finetune", "--init", str(ws), "--dataset", str(demos), "--out", str(ft),
            *online_flags(s, seed), "--bc-weight", str(s.finetune_bc_weight),
            "--anchor-weight", str(s.finetune_anchor_weight))  # fmt: skip
    return ft


def collect_demos(
    out: Path,
    name: str,
    parts: tuple[tuple[str, int], ...],
    s: Scale,
    w: list[str],
    image: str = "gray",
    prefix: str | None = None,
    hfov_deg: float | None = None,
    extra: tuple[str, ...] = (),
) -> Path:
    """DART flights, one `collect` per (family, collect seed) into out/PREFIX-FAMILY,
    merged into out/name. The same collect seed flies the same scenes and flights whatever
    `image` or the camera's field of view `hfov_deg` (default: the toolkit's) is. `prefix`
    defaults to "demos" (with the image kind when it is not gray); `extra`: more collect
    flags."""
    merged = out / name
    if not (merged / "meta" / "info.json").exists():
        paths = []
        if prefix is None:
            prefix = "demos" if image == "gray" else f"demos-{image}"
        for family, seed in parts:
            part = out / (f"{prefix}-{family}" if seed == 0 else f"{prefix}-{family}-seed{seed}")
            toolkit(out, "collect", "--family", family, "--episodes", str(s.demos_per_family),
                    "--out", str(part), "--action-noise", str(s.noise), "--seed", str(seed),
                    "--velocity-gain", str(s.velocity_gain), *expert_flags(s), "--image", image,
                    *([] if hfov_deg is None else ["--hfov-deg", f"{hfov_deg:g}"]), *extra,
                    *w)  # fmt: skip
            paths.append(str(part))
        toolkit(out, "dataset", "merge", str(merged), *paths)
    return merged


def demo_parts(s: Scale) -> tuple[tuple[str, int], ...]:
    """The (family, collect seed) parts of a scale's demos: `columns` and `cylinders`."""
    return tuple((f, k) for f in ("columns", "cylinders") for k in range(s.demo_parts))


def pretrain(out: Path, run: Path, demos: Path, s: Scale, seed: int, *extra: str) -> Path:
    toolkit(out, "pretrain", "--dataset", str(demos), "--out", str(run), "--steps",
            str(s.bc_steps), "--seed", str(seed), "--lr", str(s.bc_lr),
            "--schedule", s.bc_schedule, *extra)  # fmt: skip
    return run


def run_study(out: Path, s: Scale, workers: int, store: Path | None = None) -> None:
    """Every arm, unit by unit (`records`): a unit whose evaluations are all in `out` (or
    came back from `store`) trains nothing; each finished unit is kept in `store`."""
    w = ["--workers", str(workers)]

    def unit(evals: Evals, runs: tuple[str, ...] = ()) -> None:
        if store is not None:
            records.keep(out, store, evals, runs)

    @cache
    def demos() -> Path:
        return collect_demos(out, "demos", demo_parts(s), s, w)

    for arm, policy in (("straight", "straight"), ("expert", "expert"), ("shipped", str(SHIPPED))):
        evaluate(out, arm, 0, policy, SUITES, s, workers)
        unit(((arm, 0, SUITES),))
    # Seed by seed, each evaluated as soon as it is trained, so a stopped study has whole
    # seeds. The curve: each round's policy but the last (that is the dagger arm; iteration
    # 0 is the BC arm), on the held-out suite.
    for seed in s.seeds:
        curve = [(f"dagger-it{n}", seed, ("heldout",)) for n in s.round_ends()[:-1]]
        fenced = [("fenced", seed, SUITES)] if s.fence else []
        evals = (*((a, seed, SUITES) for a in ("bc", "dagger", "ours")), *curve, *fenced)
        runs = (*(f"dagger-s{seed}-r{k}" for k in range(1, len(s.rounds) + 1)), f"ours-s{seed}")
        if not records.evaluated(out, evals):
            bc = pretrain(out, out / f"bc-s{seed}", demos(), s, seed)
            dagger = dagger_rounds(out, bc, demos(), s, seed, w)
            evaluate(out, "bc", seed, str(bc), SUITES, s, workers)
            evaluate(out, "dagger", seed, str(dagger), SUITES, s, workers)
            if s.fence:
                from toolkit.agents.ensemble import make_fenced

                run = make_fenced(dagger, out / f"fenced-s{seed}", *s.fence)
                evaluate(out, "fenced", seed, str(run), SUITES, s, workers)
            ours = fine_tune(out, dagger, demos(), s, seed)
            evaluate(out, "ours", seed, str(ours), SUITES, s, workers)
            for r, n in enumerate(s.round_ends()[:-1], start=1):
                round_run = str(out / f"dagger-s{seed}-r{r}")
                evaluate(out, f"dagger-it{n}", seed, round_run, ("heldout",), s, workers)
        unit(evals, runs)
    # The widening ablation: as many flights, all upright `columns` (no tilted, lying or
    # floating cylinders), BC only.
    for seed in s.ablation_seeds:
        if s.narrow_ablation and not records.evaluated(out, (("bc-narrow", seed, SUITES),)):
            narrow = collect_demos(out, "demos-narrow", (("columns", 0), ("columns", 1)), s, w)
            bc = pretrain(out, out / f"bc-narrow-s{seed}", narrow, s, seed)
            evaluate(out, "bc-narrow", seed, str(bc), SUITES, s, workers)
        if s.narrow_ablation:
            unit((("bc-narrow", seed, SUITES),))
        # The paper's DDPG from random initialisation, with fine-tuning's budget.
        if not records.evaluated(out, (("scratch", seed, SUITES),)):
            run = out / f"scratch-s{seed}"
            toolkit(out, "scratch", "--out", str(run), *online_flags(s, seed))
            evaluate(out, "scratch", seed, str(run), SUITES, s, workers)
        unit((("scratch", seed, SUITES),))
    # What the GRU and the image buy: the dagger arm's whole chain with one thing changed,
    # arm by arm, so a stopped study has one ablation on every seed before the next starts.
    depth_demos = cache(lambda: collect_demos(
        out, "demos-depth", demo_parts(s), s, w, image="depth"))  # fmt: skip
    for arm, data, extra in (("nogru", demos, ("--no-gru",)), ("depth", depth_demos, ())):
        for seed in planned_seeds(s)[arm]:
            runs = tuple(f"{arm}-s{seed}-r{k}" for k in range(1, len(s.rounds) + 1))
            if not records.evaluated(out, ((arm, seed, SUITES),)):
                bc = pretrain(out, out / f"{arm}-bc-s{seed}", data(), s, seed, *extra)
                run = dagger_rounds(out, bc, data(), s, seed, w, name=arm)
                evaluate(out, arm, seed, str(run), SUITES, s, workers)
            unit(((arm, seed, SUITES),), runs)


def planned_seeds(s: Scale) -> dict[str, tuple[int, ...]]:
    """Each arm's seeds at scale `s`: the units `run_study` trains and evaluates, and
    `progress` counts."""
    chain = s.seeds if s.chain_ablation_seeds is None else s.chain_ablation_seeds
    return {
        **{arm: (0,) for arm in ("straight", "expert", "shipped")},
        **{arm: s.seeds for arm in ("bc", "dagger", "ours")},
        **({"fenced": s.seeds} if s.fence else {}),
        **({"bc-narrow": s.ablation_seeds} if s.narrow_ablation else {}),
        "scratch": s.ablation_seeds,
        "nogru": chain,
        "depth": chain,
    }


def progress(out: Path, s: Scale) -> str:
    """'' when every planned arm's seeds are evaluated in `out`, else what is still to run
    (a study written part way, between sessions)."""
    todo = []
    for arm, seeds in planned_seeds(s).items():
        done = [k for k in seeds if records.evaluated(out, ((arm, k, SUITES),))]
        if len(done) < len(seeds):
            todo.append(f"`{arm}` {len(done)} of {len(seeds)} seeds")
    return "" if not todo else "In progress; evaluated so far: " + ", ".join(todo) + "."


def evaluate(
    out: Path,
    arm: str,
    seed: int,
    policy: str,
    suites: tuple[str, ...],
    s: Scale,
    workers: int,
    expert_labels: bool = False,
) -> None:
    """Evaluate under out/eval/ARM-SEED/SUITE. With `expert_labels`, s's expert (margin and
    velocity gain) labels every visited state too."""
    from toolkit.eval.runner import EvalConfig
    from toolkit.eval.runner import evaluate as run_eval

    for suite in suites:
        where = out / "eval" / f"{arm}-{seed}" / suite
        if not (where / "results.json").exists():
            labels = ["--expert-labels", "--velocity-gain", str(s.velocity_gain)]
            flags = " ".join([f"--suite {suite} --episodes {s.eval_episodes}", *margin_flag(s),
                              *(labels if expert_labels else [])])  # fmt: skip
            print(f"+ eval {arm}-{seed} on {suite} (toolkit eval --policy {policy} {flags})",
                  flush=True)  # fmt: skip
            cfg = EvalConfig(
                policy=policy,
                episodes=s.eval_episodes,
                suite=suite,
                workers=workers,
                max_episode_steps=s.max_episode_steps,
                videos=False,
                expert_margin=s.expert_margin,
            )
            if expert_labels:
                cfg = replace(cfg, expert_labels=True, velocity_gain=s.velocity_gain)
            with timed(out, "eval", where):
                run_eval(cfg, where)


V3_NOTE = "the gray arms' early BC and DAgger calls predate the log, so it undercounts them"
V6_NOTE = (
    "but `depth`'s: its first BC call (steps 0-11.8k, about 25 minutes) and first demo calls"
    " were killed to end a session, and a killed call logs nothing, so it and the total leave"
    " out about 30 minutes"
)
V3 = (
    "Study v3, on the recipe before the shipped policy's (the 0.2 m expert, BC at 3000"
    " steps, three DAgger rounds): [`results-v3.md`](results-v3.md)."
)
V4 = (
    "Study v4, the shipped recipe with a `bc-narrow` ablation and no fence:"
    " [`results-v4.md`](results-v4.md)."
)
V5_SEE = (
    "Study v5, the same recipe on a quarter of the demos and BC at 6000 steps, with the"
    " probes that led to this recipe: [`results-v5.md`](results-v5.md)."
)
# Per scale, write_results's keywords. The newest study is docs/results.md; earlier ones keep
# their own files.
WRITTEN: dict[str, dict[str, str | bool]] = {
    "full": dict(title="Results study v3", note=V3_NOTE, stem="results-v3", figures="v3"),
    "v4": dict(title="Results study v4", see_also=V3, stem="results-v4", figures="v4"),
    "v5": dict(
        title="Results study v5",
        see_also=f"{V4} {V3}",
        stem="results-v5",
        figures="v5",
        command="make results-v5",
    ),
    "v6": dict(
        title="Results study v6", note=V6_NOTE, see_also=f"{V5_SEE} {V4} {V3}", probes=False
    ),
    "smoke": dict(title="Results study (smoke)"),
}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--scale", choices=tuple(SCALES), default="v6")
    p.add_argument("--out", type=Path, default=None)
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--docs", type=Path, default=ROOT / "docs")
    p.add_argument("--seeds", type=int, nargs="+", default=None, help="default: the scale's")
    p.add_argument(
        "--docs-only", action="store_true", help="write the docs from the records, train nothing"
    )
    args = p.parse_args()
    os.environ.setdefault("MUJOCO_GL", "egl")
    os.environ.setdefault("HF_HUB_OFFLINE", "1")
    out = args.out or ROOT / "out" / f"study-{args.scale}"
    scale = SCALES[args.scale]
    if args.seeds is not None:
        scale = replace(scale, seeds=tuple(args.seeds))
    # The records of finished units, committed with the docs: a session on a fresh
    # machine resumes from them.
    store = args.docs / f"study-{args.scale}"
    print(f"{records.restore(store, out)} records restored from {store}", flush=True)
    if not args.docs_only:
        run_study(out, scale, args.workers, store)
    from experiments.results import write_results

    full = SCALES[args.scale]  # what is still to run counts the scale's seeds, not --seeds'
    written = write_results(
        out, args.docs, scale, **WRITTEN[args.scale], progress=progress(out, full)
    )
    print(f"wrote {written}")


if __name__ == "__main__":
    main()
