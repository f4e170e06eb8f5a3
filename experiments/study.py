"""The results study: does imitation-bootstrapped fine-tuning beat the paper's DDPG and
plain BC on held-out obstacle shapes?

Arms, each over SEEDS on the same online budget (env steps):
  a. bc       BC only (the pretrained actor, no online step)
  b. ours     BC + critic warm-start + DDPG fine-tune (demo buffer, actor-frozen warm-up)
  c. scratch  the paper's DDPG from random initialisation, no demos
  d. nogru    arm b with the no-GRU actor/critic (frames stacked as channels)
  e. naive    fine-tune from BC with a fresh critic and no actor warm-up (the dip)

Every stage is a `toolkit` command, and every command resumes, so rerunning after a kill
or in a later session continues where it stopped (a stage that finished leaves a `.done`
marker). Independent stages run `--jobs` at a time. `write_results` then turns the
evaluations and training logs into `docs/results.md` and its figures.

    python experiments/study.py                 # the full study (hours on 2 CPU cores)
    python experiments/study.py --scale smoke   # minutes: checks the plumbing only
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time
from dataclasses import dataclass, replace
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SUITES = ("train", "heldout", "moved-start")


@dataclass(frozen=True)
class StudyConfig:
    out: Path = ROOT / "out" / "study"
    docs: Path = ROOT / "docs"
    seeds: tuple[int, ...] = (0, 1, 2)
    episodes: int = 150  # expert flights on `columns`, the paper's training family
    action_noise: float = 0.15  # DART noise on the executed command; labels stay clean
    bc_steps: int = 1000
    warmstart_steps: int = 1000
    env_steps: int = 2000  # the online budget of every online arm (sized to 2 CPU cores)
    eval_every: int = 400
    eval_episodes: int = 8  # per online evaluation, on the held-out `boxes` family
    bc_weight: float = 0.4  # TD3+BC's alpha = 2.5
    actor_warmup: int = 500
    suite_episodes: int = 8  # per suite row and seed in the final evaluations
    jobs: int = 2


SCALES = {
    "full": StudyConfig(),
    "smoke": StudyConfig(
        out=ROOT / "out" / "study-smoke",
        docs=ROOT / "out" / "study-smoke" / "docs",
        seeds=(0, 1),
        episodes=4,
        bc_steps=20,
        warmstart_steps=20,
        env_steps=60,
        eval_every=30,
        eval_episodes=1,
        actor_warmup=20,
        suite_episodes=1,
    ),
}


@dataclass
class Stage:
    name: str
    argv: list[str]
    after: tuple[str, ...] = ()


def _argv(*parts) -> list[str]:
    return [str(p) for p in parts]


def stages(c: StudyConfig) -> list[Stage]:
    """The study as `toolkit` command lines, in the order they should start."""
    o = c.out
    data = o / "data"
    online = _argv(
        "--env-steps", c.env_steps, "--eval-every", c.eval_every,
        "--eval-episodes", c.eval_episodes, "--family", "columns", "--eval-family", "boxes",
    )  # fmt: skip
    ours = _argv("--bc-weight", c.bc_weight, "--actor-warmup", c.actor_warmup)
    collect = _argv(
        "collect", "--family", "columns", "--episodes", c.episodes, "--out", data,
        "--action-noise", c.action_noise,
    )  # fmt: skip
    out = [Stage("data", collect)]
    for s in c.seeds:
        seed = _argv("--seed", s)
        bc, ws, bcn, wsn = (o / f"{k}_s{s}" for k in ("bc", "ws", "bc_nogru", "ws_nogru"))
        pre = _argv("pretrain", "--dataset", data, "--steps", c.bc_steps, *seed, "--out")
        warm = _argv("warmstart", "--dataset", data, "--steps", c.warmstart_steps, *seed)
        fine = _argv("finetune", "--dataset", data, *online, *seed)
        out += [
            Stage(f"bc_s{s}", [*pre, str(bc)], ("data",)),
            Stage(f"bc_nogru_s{s}", [*pre, str(bcn), "--no-gru"], ("data",)),
            Stage(f"ws_s{s}", [*warm, *_argv("--init", bc, "--out", ws)], (f"bc_s{s}",)),
            Stage(
                f"ws_nogru_s{s}", [*warm, *_argv("--init", bcn, "--out", wsn)], (f"bc_nogru_s{s}",)
            ),
            Stage(
                f"ours_s{s}",
                [*fine, *ours, *_argv("--init", ws, "--out", o / f"ours_s{s}")],
                (f"ws_s{s}",),
            ),
            Stage(
                f"nogru_s{s}",
                [*fine, *ours, *_argv("--init", wsn, "--out", o / f"nogru_s{s}")],
                (f"ws_nogru_s{s}",),
            ),
            Stage(
                f"naive_s{s}",
                [
                    *fine,
                    *_argv("--bc-weight", c.bc_weight, "--actor-warmup", 0),
                    *_argv("--init", bc, "--out", o / f"naive_s{s}"),
                ],
                (f"bc_s{s}",),
            ),
            Stage(f"scratch_s{s}", _argv("scratch", *online, *seed, "--out", o / f"scratch_s{s}")),
        ]
    runs = [(f"{arm}_s{s}", (f"{arm}_s{s}",)) for arm in ARMS for s in c.seeds]
    for run, after in [*runs, ("expert", ())]:
        policy = "expert" if run == "expert" else o / run
        for suite in SUITES:
            argv = _argv(
                "eval", "--policy", policy, "--suite", suite, "--episodes", c.suite_episodes,
                "--out", o / "eval" / f"{run}_{suite}", "--no-videos",
            )  # fmt: skip
            out.append(Stage(f"eval_{run}_{suite}", argv, after))
    return out


ARMS = ("bc", "ours", "scratch", "nogru", "naive")


def run_stages(c: StudyConfig, todo: list[Stage]) -> None:
    """Run stages whose dependencies are done, `c.jobs` at a time; stop at a failure."""
    logs = c.out / "logs"
    logs.mkdir(parents=True, exist_ok=True)
    done = {s.name for s in todo if (logs / f"{s.name}.done").exists()}
    pending = [s for s in todo if s.name not in done]
    env = {**os.environ, "HF_HUB_OFFLINE": "1", "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}
    if c.jobs > 1:  # one core per job; torch's default would oversubscribe
        env.update(OMP_NUM_THREADS="1", MKL_NUM_THREADS="1")
    toolkit = [sys.executable, "-m", "toolkit.cli"]
    running: dict[str, tuple[subprocess.Popen, float, object]] = {}
    total = len(todo)
    while pending or running:
        for s in list(pending):
            if len(running) >= c.jobs:
                break
            if all(a in done for a in s.after):
                log = open(logs / f"{s.name}.log", "a")
                proc = subprocess.Popen(
                    toolkit + s.argv, stdout=log, stderr=subprocess.STDOUT, env=env
                )
                running[s.name] = (proc, time.time(), log)
                pending.remove(s)
                print(f"[{len(done)}/{total}] start {s.name}", flush=True)
        time.sleep(1.0)
        for name, (proc, t0, log) in list(running.items()):
            if proc.poll() is None:
                continue
            del running[name]
            log.close()
            if proc.returncode != 0:
                for p, _, _ in running.values():
                    p.wait()
                raise SystemExit(
                    f"stage {name} failed (exit {proc.returncode}); see {logs / name}.log"
                )
            (logs / f"{name}.done").write_text(f"{time.time() - t0:.0f} s\n")
            done.add(name)
            print(f"[{len(done)}/{total}] done  {name} in {time.time() - t0:.0f} s", flush=True)


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument("--scale", choices=SCALES, default="full")
    p.add_argument("--jobs", type=int, help="stages at a time (default: the scale's)")
    p.add_argument("--report-only", action="store_true", help="rewrite docs from finished stages")
    args = p.parse_args(argv)
    c = SCALES[args.scale]
    if args.jobs:
        c = replace(c, jobs=args.jobs)
    sys.path.insert(0, str(ROOT))
    if not args.report_only:
        run_stages(c, stages(c))
    from experiments.results import write_results

    path = write_results(c)
    print(f"results in {path}")


if __name__ == "__main__":
    main()
