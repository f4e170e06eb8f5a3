"""`toolkit dagger`: the learner flies, the OMPL expert relabels every state it visits.

Each iteration k = 1..N:
1. fly `episodes` new training scenes with the current policy (inside `toolkit fence` with
   `fenced_rollouts`); the expert takes over beyond a fallback radius of k * `fallback_step`
   metres from its plan (growing from 0, as in Agile Autonomy), and every visited state's
   expert command is stored as `action.expert` (a `toolkit collect --learner` dataset, so
   crash-safe and parallel);
2. merge the demos and all iterations' flights with lerobot's `aggregate_datasets`;
3. retrain on the aggregate, starting from the previous iteration's weights;
4. evaluate on the held-out suite and append a row to `metrics.jsonl`.

Every stage is a resumable directory under OUT/iter-k, so a killed run picks up at the
iteration (and inside it, the block or checkpoint) where it stopped. OUT itself ends up a
loadable run holding the last iteration's weights.
"""

from __future__ import annotations

import shutil
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from toolkit.agents import checkpoint as ck
from toolkit.agents.bc import BCConfig, bc_dict, pretrain
from toolkit.collect.expert import ExpertConfig, with_margin
from toolkit.collect.planner import PlannerConfig
from toolkit.sim.families import TRAIN_FAMILIES
from toolkit.utils.backends import DEFAULT_BACKEND
from toolkit.utils.errors import ConfigError, require_int, require_nonneg
from toolkit.utils.plotting import line_plot

RUN_FILES = ("actor.safetensors", ck.NORMALIZER)


@dataclass(frozen=True)
class DaggerConfig:
    iterations: int = 3
    episodes: int = 50  # learner flights per iteration
    fallback_step: float = 1.0  # m added to the fallback radius per iteration
    family: str = "columns"
    workers: int = 1
    seed: int = 0
    eval_episodes: int = 4  # per held-out row, after each iteration; 0 skips
    # Retraining starts from converged weights with a fresh Adam: a lower, warmed-up and
    # decaying rate, and the last weights (see BCConfig.keep).
    bc: BCConfig = field(
        default_factory=lambda: BCConfig(steps=1000, lr=1e-4, schedule="cosine", keep="last")
    )
    backend: str = DEFAULT_BACKEND
    velocity_gain: float = ExpertConfig.velocity_gain  # the relabelling expert's: as the demos'
    expert_margin: float = PlannerConfig.margin  # the relabelling expert's, as the demos'
    expert_slow: float = ExpertConfig.slow_radius  # the relabelling expert's, as the demos'
    # The learner flies inside `toolkit fence`'s defaults, so no flight leaves the volume.
    fenced_rollouts: bool = False
    ray_address: str | None = None

    def __post_init__(self) -> None:
        for name in ("iterations", "episodes", "workers"):
            require_int(self, name, 1)
        if not (isinstance(self.eval_episodes, int) and self.eval_episodes >= 0):
            raise ConfigError(
                f"DaggerConfig.eval_episodes must be >= 0, got {self.eval_episodes!r}"
            )
        for name in ("fallback_step", "expert_slow"):
            require_nonneg(self, name)
        # the expert checks its margin and slowing
        with_margin(PlannerConfig(), ExpertConfig(slow_radius=self.expert_slow), self.expert_margin)
        if self.family not in TRAIN_FAMILIES:
            raise ConfigError(
                f"DaggerConfig.family must be a training family "
                f"({', '.join(TRAIN_FAMILIES)}), got {self.family!r}"
            )


def iteration_seed(seed: int, k: int) -> int:
    """The collection seed of iteration k: new scenes every iteration."""
    return int(np.random.SeedSequence(seed, spawn_key=(1_000 + k,)).generate_state(1)[0]) >> 1


def dagger(
    init: str | Path,
    dataset: str | Path,
    out: str | Path,
    cfg: DaggerConfig,
    progress: bool = True,
) -> dict:
    from toolkit.agents.ensemble import make_fenced
    from toolkit.agents.policy import load_actor
    from toolkit.collect.collector import CollectConfig, collect
    from toolkit.datasets import tools

    out, init = Path(out), Path(init)
    ck.require_kind(init, ck.read_config(init), ck.ACTOR_RUNS, "dagger")
    tools.validate(dataset)  # before an iteration's flights, not after
    _, _, init_config = load_actor(init)  # a missing or broken run fails here, in one line
    image, hfov, yaw = tools.image_of(dataset), tools.hfov_of(dataset), tools.yaw_of(dataset)
    if ck.run_image(init_config) != image:
        raise ConfigError(
            f"{dataset} holds {image} frames, {init} sees {ck.run_image(init_config)}"
        )
    if ck.run_hfov(init_config) != hfov:  # the learner flies with the demos' camera
        raise ConfigError(
            f"{dataset} holds frames {hfov:g} degrees across, {init} sees "
            f"{ck.run_hfov(init_config):g}"
        )
    if ck.run_yaw(init_config) != yaw:
        raise ConfigError(
            f"{dataset}'s camera yaw is {yaw!r}, {init}'s is {ck.run_yaw(init_config)!r}"
        )
    settings = {**asdict(cfg), "bc": bc_dict(cfg.bc)}
    # absent at their defaults, so runs started before they existed resume
    if not cfg.expert_slow:
        del settings["expert_slow"]
    if not cfg.fenced_rollouts:
        del settings["fenced_rollouts"]
    config = {
        "kind": "dagger",
        "init": str(init.resolve()),
        "dataset": str(Path(dataset).resolve()),
        "dagger": settings,
        "network": init_config["network"],
    }
    config |= ck.view_entries(image, hfov, yaw)
    ck.check_same_config(out, config)
    done = {r["iteration"] for r in ck.read_metrics(out)}
    policy, aggregate = init, [Path(dataset)]
    result = {}
    for k in range(1, cfg.iterations + 1):
        it = out / f"iter-{k}"
        radius = k * cfg.fallback_step
        data = it / "flights"
        learner = make_fenced(policy, it / "learner") if cfg.fenced_rollouts else Path(policy)
        flights = collect(
            CollectConfig(
                episodes=cfg.episodes,
                family=cfg.family,
                seed=iteration_seed(cfg.seed, k),
                keep_failures=True,
                workers=cfg.workers,
                block_size=max(1, cfg.episodes // (2 * cfg.workers)),
                learner=str(learner.resolve()),
                fallback_radius=radius,
                image=image,
                hfov_deg=hfov,
                yaw=yaw,
                velocity_gain=cfg.velocity_gain,
                expert_margin=cfg.expert_margin,
                expert_slow=cfg.expert_slow,
                backend=cfg.backend,
                ray_address=cfg.ray_address,
            ),
            data,
            progress=progress,
        )
        aggregate.append(data)
        merged = it / "aggregate"
        if not (merged / "meta" / "info.json").exists():
            shutil.rmtree(merged, ignore_errors=True)
            tools.merge(merged, aggregate)
        run = it / "policy"
        bc = BCConfig(**{**asdict(cfg.bc), "seed": cfg.bc.seed + k})
        pretrain(merged, run, bc, None, progress=progress, init=policy)
        policy = run
        if k in done:
            continue
        row = {
            "iteration": k,
            "fallback_radius": radius,
            "learner_success": flights["expert_success"],  # who flew: the learner (+ expert)
            "aggregate_frames": tools.info(merged)["frames"],
        }
        if cfg.eval_episodes:
            row.update(_heldout(run, it / "eval", cfg))
        ck.append_metrics(out, row)
        result = row
    for name in RUN_FILES:
        shutil.copyfile(Path(policy) / name, out / name)
    plot_curve(out)
    rows = ck.read_metrics(out)
    return {"iterations": len(rows), "last": rows[-1] if rows else result}


def _heldout(run: Path, where: Path, cfg: DaggerConfig) -> dict:
    from toolkit.eval.runner import EvalConfig, evaluate

    report = evaluate(
        EvalConfig(
            policy=str(run),
            episodes=cfg.eval_episodes,
            suite="heldout",
            workers=cfg.workers,
            videos=False,
        ),
        where,
        progress=False,
    )
    rates = {row: s["success_rate"] for row, s in report["suites"].items()}
    return {"heldout_success": float(np.mean(list(rates.values()))), "heldout_rows": rates}


def plot_curve(run: Path) -> Path | None:
    """Held-out success per DAgger iteration, as dagger_curve.png."""
    rows = [r for r in ck.read_metrics(run) if "heldout_success" in r]
    if not rows:
        return None
    x = [r["iteration"] for r in rows]
    series = [(x, [100 * r["heldout_success"] for r in rows], "held-out (mean of rows)")]
    series.append((x, [100 * r["learner_success"] for r in rows], "training flights"))
    return line_plot(
        run / "dagger_curve.png", series, "DAgger iteration", "success (%)", "DAgger", ylim=(0, 100)
    )
