"""`toolkit pretrain`: behaviour cloning of the expert (MSE to its own action, `action.expert`).

Train/validation split by whole episodes; early stopping on validation loss (the best
weights are what `actor.safetensors` holds); checkpoints that resume exactly after a kill.
"""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import torch
from safetensors.torch import save_file

from toolkit.agents import checkpoint as ck
from toolkit.agents.configuration import NetworkConfig
from toolkit.agents.networks import Actor
from toolkit.agents.numerics import flush_denormals
from toolkit.datasets.memory import FrameStore, MinMaxNormalizer, TransitionSampler
from toolkit.plotting import line_plot


@dataclass(frozen=True)
class BCConfig:
    steps: int = 2000
    batch_size: int = 64
    lr: float = 1e-4  # the paper's actor learning rate
    val_fraction: float = 0.1
    eval_every: int = 100
    patience: int = 8  # evaluations without improvement before stopping
    checkpoint_every: int = 100
    max_val_samples: int = 2048
    seed: int = 0

    def __post_init__(self) -> None:
        for name in (
            "steps",
            "batch_size",
            "eval_every",
            "patience",
            "checkpoint_every",
            "max_val_samples",
        ):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value <= 0:
                raise ValueError(f"BCConfig.{name} must be a positive integer, got {value!r}")
        if not (math.isfinite(self.lr) and self.lr > 0):
            raise ValueError(f"BCConfig.lr must be positive, got {self.lr!r}")
        if not 0 <= self.val_fraction < 1:
            raise ValueError(f"BCConfig.val_fraction must be in [0, 1), got {self.val_fraction!r}")


def bc_loss(actor: Actor, batch, normalizer: MinMaxNormalizer) -> torch.Tensor:
    return torch.mean((actor(batch.image, normalizer(batch.state)) - batch.expert_action) ** 2)


@torch.no_grad()
def evaluate(
    actor: Actor, sampler: TransitionSampler, idx: np.ndarray, normalizer, batch_size: int
) -> float:
    actor.eval()
    total = 0.0
    for start in range(0, len(idx), batch_size):
        b = sampler.batch(idx[start : start + batch_size])
        total += float(bc_loss(actor, b, normalizer)) * len(b.index)
    actor.train()
    return total / len(idx)


@flush_denormals()
def pretrain(
    dataset: str | Path, out: str | Path, cfg: BCConfig, net: NetworkConfig, progress: bool = True
) -> dict:
    from tqdm import tqdm

    out = Path(out)
    config = {
        "kind": "bc",
        "dataset": str(Path(dataset).resolve()),
        "bc": asdict(cfg),
        "network": net.to_dict(),
    }
    ck.check_same_config(out, config)
    store = FrameStore.load(dataset)
    train_idx, val_idx = (
        store.split_episodes(cfg.val_fraction, cfg.seed)
        if cfg.val_fraction
        else (np.arange(len(store)), np.arange(0))
    )
    normalizer = MinMaxNormalizer.fit(store.states)
    save_file(
        {k: torch.from_numpy(v) for k, v in normalizer.state_dict().items()},
        str(out / ck.NORMALIZER),
    )

    torch.manual_seed(cfg.seed)
    actor = Actor(net)
    opt = torch.optim.Adam(actor.parameters(), lr=cfg.lr)
    sampler = TransitionSampler(store, train_idx, seed=cfg.seed)
    val_rng = np.random.default_rng(cfg.seed + 1)
    val_idx = (
        np.sort(val_rng.permutation(val_idx)[: cfg.max_val_samples]) if len(val_idx) else val_idx
    )
    step, best, bad = 0, math.inf, 0

    saved = ck.read_checkpoint(out)
    if saved is not None:
        tensors, meta = saved
        actor.load_state_dict({k[6:]: v for k, v in tensors.items() if k.startswith("actor.")})
        ck.restore_optimizer(opt, tensors, meta["optimizer"], "opt")
        ck.set_rng_state(sampler.rng, meta["sampler_rng"])
        torch.set_rng_state(tensors["torch_rng"])
        step, best, bad = meta["step"], meta["best"], meta["bad"]
        ck.truncate_metrics(out, step)
    elif (out / ck.METRICS).exists():
        (out / ck.METRICS).unlink()

    def save_state():
        tensors = {f"actor.{k}": v for k, v in actor.state_dict().items()}
        opt_t, opt_meta = ck.optimizer_tensors(opt, "opt")
        tensors.update(opt_t)
        tensors["torch_rng"] = torch.get_rng_state()
        ck.write_checkpoint(
            out,
            tensors,
            {
                "step": step,
                "best": best,
                "bad": bad,
                "optimizer": opt_meta,
                "sampler_rng": ck.rng_state(sampler.rng),
            },
        )

    actor.train()
    bar = tqdm(total=cfg.steps, initial=step, desc="pretrain", unit="step", disable=not progress)
    t0, window = time.perf_counter(), []
    stopped_early = False
    while step < cfg.steps:
        batch = sampler.sample(cfg.batch_size)
        loss = bc_loss(actor, batch, normalizer)
        opt.zero_grad(set_to_none=True)
        loss.backward()
        opt.step()
        step += 1
        window.append(loss.detach())
        bar.update(1)
        if step % cfg.eval_every == 0 or step == cfg.steps:
            train_loss = float(torch.stack(window).mean())
            window = []
            row = {
                "step": step,
                "train_loss": train_loss,
                "samples_per_s": cfg.batch_size
                * cfg.eval_every
                / max(time.perf_counter() - t0, 1e-9),
            }
            t0 = time.perf_counter()
            if len(val_idx):
                val = evaluate(actor, sampler, val_idx, normalizer, 256)
                row["val_loss"] = val
                if val < best - 1e-7:
                    best, bad = val, 0
                    ck.save_module(actor, out / "actor.safetensors")
                else:
                    bad += 1
            else:
                ck.save_module(actor, out / "actor.safetensors")
            ck.append_metrics(out, row)
            bar.set_postfix(
                loss=f"{train_loss:.4f}", val=f"{row.get('val_loss', float('nan')):.4f}"
            )
            if bad >= cfg.patience:
                stopped_early = True
        if step % cfg.checkpoint_every == 0 or step == cfg.steps or stopped_early:
            save_state()
        if stopped_early:
            break
    bar.close()
    if not (out / "actor.safetensors").exists():
        ck.save_module(actor, out / "actor.safetensors")
    plot_losses(out)
    return {"step": step, "best_val_loss": best, "stopped_early": stopped_early}


def plot_losses(run: Path) -> Path | None:
    """The loss curve (the paper's Fig. 5) as loss_curve.png."""
    rows = ck.read_metrics(run)
    if not rows:
        return None
    steps = [r["step"] for r in rows]
    series = [(steps, [r["train_loss"] for r in rows], "train")]
    if "val_loss" in rows[0]:
        series.append((steps, [r["val_loss"] for r in rows], "validation"))
    return line_plot(
        Path(run) / "loss_curve.png",
        series,
        "update",
        "MSE to expert action",
        "behaviour cloning",
        logy=True,
    )
