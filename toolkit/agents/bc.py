"""`toolkit pretrain`: behaviour cloning of the expert (MSE to its own action, `action.expert`).

Train/validation split by whole episodes; early stopping on validation loss (the best
weights are what `actor.safetensors` holds), or with `keep="last"` the last step's weights
(DAgger: its aggregate's validation episodes include ones the initial weights were trained
on, so "best" would pick the least-retrained weights); checkpoints that resume exactly.
"""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import torch

from toolkit.agents import checkpoint as ck
from toolkit.agents.configuration import NetworkConfig
from toolkit.agents.depth_aux import DepthAuxConfig, DepthHead, depth_targets
from toolkit.agents.frames import store_in_frame
from toolkit.agents.losses import (
    LOSSES,
    action_mse,
    bc_loss,
    mirror_flags,
    mirrored,
    per_target,
    window_targets,
    windowed_losses,
)
from toolkit.agents.networks import Actor, training_layout
from toolkit.agents.numerics import flush_denormals, resolve_precision
from toolkit.datasets.memory import FrameStore, MinMaxNormalizer, TransitionSampler
from toolkit.utils.errors import ConfigError, require_choice, require_int
from toolkit.utils.plotting import line_plot


@dataclass(frozen=True)
class BCConfig:
    steps: int = 2000
    batch_size: int = 64
    lr: float = 1e-4  # the paper's actor learning rate
    val_fraction: float = 0.1
    eval_every: int = 100
    patience: int = 30  # evaluations without improvement before stopping (BC plateaus early)
    checkpoint_every: int = 100
    max_val_samples: int = 2048
    seed: int = 0
    window: int = 4  # consecutive frames per sampled window; 0: independent samples
    precision: str = "auto"  # "bf16" autocast, "fp32", or "auto": bf16 where the CPU has it
    augment: bool = False  # camera-like brightness, contrast, noise and shifts
    schedule: str = "constant"  # or "cosine": linear warm-up, then cosine decay to 0
    keep: str = "best"  # weights to keep: "best" validation loss, or the "last" step
    dodge_weight: float = 0.0  # k: samples weigh 1 + k x their label's part across the goal
    mirror: bool = False  # reflect half the samples left-right (losses.mirrored)
    loss: str = "mse"  # or "l1" (losses.LOSSES); validation is the MSE either way

    def __post_init__(self) -> None:
        for name in (
            "steps",
            "batch_size",
            "eval_every",
            "patience",
            "checkpoint_every",
            "max_val_samples",
        ):
            require_int(self, name, 1)
        if not (math.isfinite(self.lr) and self.lr > 0):
            raise ConfigError(f"BCConfig.lr must be positive, got {self.lr!r}")
        require_int(self, "seed", 0)
        if isinstance(self.window, bool) or not isinstance(self.window, int) or self.window < 0:
            raise ConfigError(
                f"BCConfig.window must be a non-negative integer, got {self.window!r}"
            )
        require_choice(self, "precision", PRECISIONS)
        require_choice(self, "schedule", SCHEDULES)
        require_choice(self, "keep", KEEPS)
        require_choice(self, "loss", LOSSES)
        if not (math.isfinite(self.dodge_weight) and self.dodge_weight >= 0):
            raise ConfigError(
                f"BCConfig.dodge_weight must be non-negative, got {self.dodge_weight!r}"
            )
        if not 0 <= self.val_fraction < 1:
            raise ConfigError(f"BCConfig.val_fraction must be in [0, 1), got {self.val_fraction!r}")


def bc_dict(cfg: BCConfig) -> dict:
    """The config as a run records it; `dodge_weight`, `mirror` and `loss` only where they
    are set, so runs made before they existed resume."""
    d = asdict(cfg)
    for name, unset in (("dodge_weight", 0.0), ("mirror", False), ("loss", "mse")):
        if d[name] == unset:
            del d[name]
    return d


PRECISIONS = ("auto", "bf16", "fp32")
SCHEDULES = ("constant", "cosine")
KEEPS = ("best", "last")


def learning_rate(cfg: BCConfig, step: int) -> float:
    """The rate for update `step` (0-based). A pure function of the step, so a resumed run
    needs no scheduler state. Cosine warms up over the first 5% of the steps: a restarted
    Adam's first updates are the size of the rate whatever the gradient (DAgger retrains
    converged weights)."""
    if cfg.schedule == "constant":
        return cfg.lr
    warm = max(1, cfg.steps // 20)
    if step < warm:
        return cfg.lr * (step + 1) / warm
    return 0.5 * cfg.lr * (1 + math.cos(math.pi * (step - warm) / max(1, cfg.steps - warm)))


@torch.no_grad()
def evaluate(
    actor: Actor, sampler: TransitionSampler, idx: np.ndarray, normalizer, batch_size: int
) -> float:
    actor.eval()
    total = 0.0
    for start in range(0, len(idx), batch_size):
        b = sampler.batch(idx[start : start + batch_size])
        total += float(action_mse(actor, b, normalizer)) * len(b.index)
    actor.train()
    return total / len(idx)


@flush_denormals()
def pretrain(
    dataset: str | Path,
    out: str | Path,
    cfg: BCConfig,
    net: NetworkConfig | None,
    progress: bool = True,
    init: str | Path | None = None,
    depth_aux: DepthAuxConfig | None = None,
) -> dict:
    """Train `net` from scratch, or `init`'s network from its weights and normaliser
    (DAgger's retraining; `net` is then ignored). `depth_aux` adds a depth head's loss."""
    from tqdm import tqdm

    from toolkit.datasets.tools import hfov_of, image_of, yaw_of

    out = Path(out)
    image, hfov = image_of(dataset), hfov_of(dataset)
    if init is not None:
        from toolkit.agents.policy import load_actor

        init_actor, init_normalizer, init_config = load_actor(init)
        net = init_actor.cfg
        if ck.run_image(init_config) != image:
            raise ConfigError(
                f"{dataset} holds {image} frames, {init} was trained on "
                f"{ck.run_image(init_config)} ones"
            )
    config = {
        "kind": "bc",
        "dataset": str(Path(dataset).resolve()),
        "bc": bc_dict(cfg),
        "network": net.to_dict(),
    }
    if init is not None:
        config["init"] = str(Path(init).resolve())
    # A run takes its demos' camera; an init from another field of view is a fine-tune onto it.
    config |= ck.view_entries(image, hfov, yaw_of(dataset))
    if depth_aux is not None:
        if image != "gray" or not (cfg.window > 0 and net.use_gru):
            raise ConfigError("--depth-aux needs gray frames, the GRU and --window > 0")
        if cfg.mirror:
            raise ConfigError("--depth-aux does not mirror its depth targets: drop --mirror")
        config["depth_aux"] = depth_aux.to_dict()
    ck.check_same_config(out, config)
    precision = resolve_precision(cfg.precision)
    store = store_in_frame(FrameStore.load(dataset), net.frame)
    train_idx, val_idx = (
        store.split_episodes(cfg.val_fraction, cfg.seed)
        if cfg.val_fraction
        else (np.arange(len(store)), np.arange(0))
    )
    normalizer = init_normalizer if init is not None else MinMaxNormalizer.fit(store.states)
    ck.save_normalizer(out, normalizer)

    torch.manual_seed(cfg.seed)
    actor = Actor(net)
    if init is not None:
        actor.load_state_dict(init_actor.state_dict())
    training_layout(actor)
    opt = torch.optim.Adam(actor.parameters(), lr=cfg.lr)
    modules, optimizers = {"actor": actor}, {"opt": opt}
    head = None
    if depth_aux is not None:
        head = DepthHead(net.feature_dim, depth_targets(store, depth_aux))
        modules["depth_head"] = head
        optimizers["depth_opt"] = torch.optim.Adam(head.parameters(), lr=cfg.lr)
    sampler = TransitionSampler(store, train_idx, seed=cfg.seed)
    val_rng = np.random.default_rng(cfg.seed + 1)
    val_idx = (
        np.sort(val_rng.permutation(val_idx)[: cfg.max_val_samples]) if len(val_idx) else val_idx
    )
    state = ck.TrainingState(modules, optimizers, {"sampler": sampler.rng})
    meta = state.restore(out) or {"step": 0, "best": math.inf, "bad": 0}
    step, best, bad = meta["step"], meta["best"], meta["bad"]

    actor.train()
    bar = tqdm(total=cfg.steps, initial=step, desc="pretrain", unit="step", disable=not progress)
    t0, window, depth_window = time.perf_counter(), [], []
    stopped_early = False
    windowed = cfg.window > 0 and net.use_gru
    autocast = torch.autocast("cpu", dtype=torch.bfloat16, enabled=precision == "bf16")
    while step < cfg.steps:
        with autocast:
            if windowed:
                n = max(1, cfg.batch_size // cfg.window)
                starts = sampler.indices[sampler.rng.integers(0, len(sampler.indices), n)]
                targets = window_targets(store, starts, cfg.window)
                flags = None
                if cfg.mirror:  # one flag per window, so its shared frames are encoded once
                    flags = per_target(store, starts, cfg.window, mirror_flags(sampler.rng, n))
                loss, depth = windowed_losses(
                    actor, sampler, targets, normalizer, cfg.augment, head, cfg.dodge_weight, flags,
                    cfg.loss,
                )  # fmt: skip
            else:
                batch = sampler.sample(cfg.batch_size)
                if cfg.mirror:
                    batch = mirrored(batch, mirror_flags(sampler.rng, cfg.batch_size))
                loss = bc_loss(actor, batch, normalizer, cfg.dodge_weight, cfg.loss)
                depth = None
        for o in optimizers.values():
            o.zero_grad(set_to_none=True)
        (loss if depth is None else loss + depth_aux.weight * depth).backward()
        for o in optimizers.values():
            for group in o.param_groups:
                group["lr"] = learning_rate(cfg, step)
            o.step()
        step += 1
        window.append(loss.detach())
        if depth is not None:
            depth_window.append(depth.detach())
        bar.update(1)
        if step % cfg.eval_every == 0 or step == cfg.steps:
            train_loss = float(torch.stack(window).mean())
            window = []
            row = {
                "step": step,
                "train_loss": train_loss,
                "precision": precision,  # what "auto" resolved to on this machine
                "samples_per_s": cfg.batch_size
                * cfg.eval_every
                / max(time.perf_counter() - t0, 1e-9),
            }
            if depth_window:
                row["depth_loss"] = float(torch.stack(depth_window).mean())
                depth_window = []
            t0 = time.perf_counter()
            if len(val_idx):
                val = evaluate(actor, sampler, val_idx, normalizer, 256)
                row["val_loss"] = val
                if val < best - 1e-7:
                    best, bad = val, 0
                    if cfg.keep == "best":
                        ck.save_module(actor, out / "actor.safetensors")
                elif cfg.keep == "best":
                    bad += 1
            if cfg.keep == "last" or not len(val_idx):
                ck.save_module(actor, out / "actor.safetensors")
            ck.append_metrics(out, row)
            bar.set_postfix(
                loss=f"{train_loss:.4f}", val=f"{row.get('val_loss', float('nan')):.4f}"
            )
            if bad >= cfg.patience:
                stopped_early = True
        if step % cfg.checkpoint_every == 0 or step == cfg.steps or stopped_early:
            state.save(out, step, best=best, bad=bad)
        if stopped_early:
            break
    bar.close()
    if not (out / "actor.safetensors").exists():
        ck.save_module(actor, out / "actor.safetensors")
    plot_losses(out, cfg.loss)
    return {"step": step, "best_val_loss": best, "stopped_early": stopped_early}


def plot_losses(run: Path, loss: str = "mse") -> Path | None:
    """The loss curve (the paper's Fig. 5) as loss_curve.png; `loss`: the training loss's."""
    rows = ck.read_metrics(run)
    if not rows:
        return None
    steps = [r["step"] for r in rows]
    series = [(steps, [r["train_loss"] for r in rows], f"train ({loss.upper()})")]
    if "val_loss" in rows[0]:
        series.append((steps, [r["val_loss"] for r in rows], "validation (MSE)"))
    path, label = Path(run) / "loss_curve.png", "loss to expert action"
    return line_plot(path, series, "update", label, "behaviour cloning", logy=True)
