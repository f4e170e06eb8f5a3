"""`toolkit warmstart`: fit a critic to the BC actor on demo transitions before any online
step, so that fine-tuning does not start from a random critic (the "unlearning" dip that
IBRL, Cal-QL and WSRL document). TD targets come from target networks with the actor's own
actions at next states; by default they are bounded below by the Monte-Carlo return."""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

import numpy as np
import torch

from toolkit.agents import checkpoint as ck
from toolkit.agents.configuration import NetworkConfig
from toolkit.agents.ddpg import DDPGConfig, Learner, calibration, demo_replay
from toolkit.agents.frames import require_world
from toolkit.agents.networks import Critic
from toolkit.agents.numerics import flush_denormals
from toolkit.agents.policy import load_actor
from toolkit.datasets.memory import FrameStore
from toolkit.utils.errors import ConfigError, require_int
from toolkit.utils.plotting import line_plot


@dataclass(frozen=True)
class WarmstartConfig:
    steps: int = 2000
    val_fraction: float = 0.2  # held-out demo episodes for the calibration figure
    eval_every: int = 200
    seed: int = 0
    ddpg: DDPGConfig = field(default_factory=DDPGConfig)

    def __post_init__(self) -> None:
        require_int(self, "seed", 0)
        for name in ("steps", "eval_every"):
            require_int(self, name, 1)
        if not 0 < self.val_fraction < 1:
            raise ConfigError(
                f"WarmstartConfig.val_fraction must be in (0, 1), got {self.val_fraction!r}"
            )


def build_critic(actor, net: NetworkConfig) -> Critic:
    """A critic sharing the actor's frozen frame encoder; its GRU starts from the actor's.
    `net` may differ from the actor's config in the critic's own switches (LayerNorm)."""
    critic = Critic(net)
    critic.trunk.encoder = actor.trunk.encoder
    if critic.trunk.gru is not None:
        critic.trunk.gru.load_state_dict(actor.trunk.gru.state_dict())
    return critic


def save_run(out: Path, learner: Learner) -> None:
    for name, module in learner.modules().items():
        ck.save_module(module, out / f"{name}.safetensors")
    ck.save_normalizer(out, learner.normalizer)


@flush_denormals()
def warmstart(
    dataset: str | Path,
    init: str | Path,
    out: str | Path,
    cfg: WarmstartConfig,
    progress: bool = True,
    critic_layernorm: bool = False,
) -> dict:
    from tqdm import tqdm

    out, init = Path(out), Path(init)
    ck.require_kind(init, ck.read_config(init), ck.ACTOR_RUNS, "warmstart")
    actor, normalizer, init_config = load_actor(init)
    net = replace(
        NetworkConfig.from_dict(init_config["network"]), critic_layernorm=critic_layernorm
    )
    require_world(net.frame, init, "warmstart")
    config = {
        "kind": "warmstart",
        "dataset": str(Path(dataset).resolve()),
        "init": str(init.resolve()),
        "warmstart": {**asdict(cfg), "ddpg": asdict(cfg.ddpg)},
        "network": net.to_dict(),
    }
    # the policy's camera travels to fine-tuning
    config |= ck.view_entries(
        ck.run_image(init_config), ck.run_hfov(init_config), ck.run_yaw(init_config)
    )
    ck.check_same_config(out, config)
    torch.manual_seed(cfg.seed)
    critic = build_critic(actor, net)
    learner = Learner(actor, critic, normalizer, cfg.ddpg)

    store = FrameStore.load(dataset)
    feats = learner.store_rows(store)
    rng = np.random.default_rng(cfg.seed)
    order = rng.permutation(store.num_episodes)
    n_val = max(1, round(cfg.val_fraction * store.num_episodes))
    if store.num_episodes < 2:
        raise ConfigError(f"{dataset}: warm-start needs at least 2 episodes (one held out)")
    train = demo_replay(store, feats, cfg.ddpg.gamma, sorted(order[n_val:]))
    val = demo_replay(store, feats, cfg.ddpg.gamma, sorted(order[:n_val]))

    state = ck.TrainingState(
        {"critic": learner.critic, "critic_target": learner.critic_target},
        {"opt": learner.critic_opt},
        {"rng": rng},
    )
    step = (state.restore(out) or {"step": 0})["step"]

    bar = tqdm(total=cfg.steps, initial=step, desc="warmstart", unit="step", disable=not progress)
    losses = []
    while step < cfg.steps:
        out_losses = learner.update(train.sample(rng, cfg.ddpg.batch_size), update_actor=False)
        losses.append(out_losses["critic_loss"])
        step += 1
        bar.update(1)
        if step % cfg.eval_every == 0 or step == cfg.steps:
            row = {
                "step": step,
                "critic_loss": float(torch.stack(losses).mean()),
                **calibration(learner, val),
            }
            losses = []
            ck.append_metrics(out, row)
            bar.set_postfix(q=f"{row['mean_q']:.2f}", mc=f"{row['mean_mc_return']:.2f}")
            state.save(out, step)
    bar.close()
    save_run(out, learner)
    result = {"step": step, **calibration(learner, val), "held_out_episodes": n_val}
    result["calibration_error"] = (
        abs(result["q_over_mc"] - 1.0) if not math.isnan(result["q_over_mc"]) else math.nan
    )
    (out / "calibration.json").write_text(json.dumps(result, indent=2))
    plot_calibration(out)
    return result


def plot_calibration(run: Path) -> Path | None:
    rows = ck.read_metrics(run)
    if not rows:
        return None
    steps = [r["step"] for r in rows]
    return line_plot(
        Path(run) / "calibration.png",
        [(steps, [r["mean_q"] for r in rows], "mean Q(s, a), held-out demos")],
        "critic update",
        "value",
        "critic warm-start calibration",
        hline=(rows[-1]["mean_mc_return"], "mean MC return"),
    )
