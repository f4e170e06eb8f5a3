"""Online DDPG: `toolkit finetune` (from a warm-started run, with a demo buffer) and
`toolkit scratch` (the paper's DDPG from random initialisation, no demos), one loop.

Read top to bottom: reset an episode, act with exploration noise, step the env, store the
episode's features when it ends, update once per env step (critic only during the
actor-frozen warm-up), evaluate on a held-out family now and then, checkpoint at episode
boundaries. Episode k's scene comes from `SeedSequence(seed, spawn_key=(k,))`, so a run
resumed from its checkpoint continues exactly as the uninterrupted run would have.
"""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

import numpy as np
import torch

from toolkit.agents import checkpoint as ck
from toolkit.agents.configuration import NetworkConfig
from toolkit.agents.ddpg import (
    DDPGConfig,
    Learner,
    act_from_rows,
    demo_replay,
)
from toolkit.agents.networks import Actor, Critic
from toolkit.agents.numerics import flush_denormals
from toolkit.agents.policy import Policy, load_actor
from toolkit.agents.replay import FeatureBatch, FeatureReplay
from toolkit.agents.warmstart import build_critic, save_run
from toolkit.datasets.memory import FrameStore, MinMaxNormalizer
from toolkit.datasets.normalize import arena_normalizer
from toolkit.sim.camera import CAMERAS
from toolkit.sim.families import FAMILIES, sample_scene
from toolkit.sim.rollout import run_episode
from toolkit.utils.errors import ConfigError, require_int

NOISES = ("gaussian", "ou")


@dataclass(frozen=True)
class OnlineConfig:
    env_steps: int = 5000
    family: str = "columns"  # where it trains
    eval_family: str = "boxes"  # held out
    eval_every: int = 1000
    eval_episodes: int = 5
    demo_ratio: float = 0.5  # share of each batch drawn from the demo buffer
    noise: str = "gaussian"
    noise_sigma: float = 0.1
    ou_theta: float = 0.15
    actor_warmup: int = 500  # env steps during which only the critic learns
    learning_starts: int = 256  # transitions before updates begin (scratch)
    max_episode_steps: int = 300
    camera: str = "raycast"  # as the demos were rendered: training and its evaluations
    checkpoint_every: int = 1000  # env steps, taken at the next episode end
    end_to_end: bool = False  # train the frame encoders too (frames, not features, in replay)
    seed: int = 0
    ddpg: DDPGConfig = field(default_factory=DDPGConfig)

    def __post_init__(self) -> None:
        for name in (
            "env_steps",
            "eval_every",
            "eval_episodes",
            "max_episode_steps",
            "checkpoint_every",
        ):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value <= 0:
                raise ConfigError(f"OnlineConfig.{name} must be a positive integer, got {value!r}")
        require_int(self, "seed", 0)
        for name in ("family", "eval_family"):
            if getattr(self, name) not in FAMILIES:
                raise ConfigError(
                    f"OnlineConfig.{name} must be one of {', '.join(FAMILIES)}, "
                    f"got {getattr(self, name)!r}"
                )
        if not 0 <= self.demo_ratio <= 1:
            raise ConfigError(f"OnlineConfig.demo_ratio must be in [0, 1], got {self.demo_ratio!r}")
        if self.noise not in NOISES:
            raise ConfigError(
                f"OnlineConfig.noise must be one of {', '.join(NOISES)}, got {self.noise!r}"
            )
        if self.camera not in CAMERAS:
            raise ConfigError(
                f"OnlineConfig.camera must be one of {', '.join(CAMERAS)}, got {self.camera!r}"
            )
        if not (math.isfinite(self.noise_sigma) and self.noise_sigma >= 0):
            raise ConfigError(f"OnlineConfig.noise_sigma must be >= 0, got {self.noise_sigma!r}")
        if self.actor_warmup < 0 or self.learning_starts < 0:
            raise ConfigError(
                "OnlineConfig.actor_warmup and OnlineConfig.learning_starts must be >= 0"
            )


class Noise:
    """Gaussian, or Ornstein-Uhlenbeck (reset at each episode start)."""

    def __init__(self, cfg: OnlineConfig, rng: np.random.Generator) -> None:
        self.cfg, self.rng, self.x = cfg, rng, np.zeros(3)

    def reset(self) -> None:
        self.x = np.zeros(3)

    def __call__(self) -> np.ndarray:
        c = self.cfg
        if c.noise == "gaussian":
            return self.rng.normal(0.0, c.noise_sigma, 3)
        self.x = self.x - c.ou_theta * self.x + c.noise_sigma * self.rng.normal(size=3)
        return self.x


def episode_seed(seed: int, k: int) -> int:
    return int(np.random.SeedSequence(seed, spawn_key=(k,)).generate_state(1)[0]) & 0x7FFFFFFF


def _cat(a: FeatureBatch, b: FeatureBatch) -> FeatureBatch:
    return FeatureBatch(*(torch.cat([x, y]) for x, y in zip(a, b, strict=True)))


def evaluate(
    actor: Actor,
    normalizer: MinMaxNormalizer,
    family: str,
    episodes: int,
    seed: int,
    max_episode_steps: int,
    camera: str = "raycast",
) -> dict:
    """Deterministic policy on fixed held-out scenes (the same at every evaluation)."""
    from toolkit.sim.env import UavAvoidEnv

    was_training = actor.training
    policy = Policy(actor, normalizer)
    env = UavAvoidEnv(family=family, max_episode_steps=max_episode_steps, camera=camera)
    successes, returns = [], []
    for k in range(episodes):
        # The scene env.reset(seed=...) would draw, chosen here so the shared loop flies it.
        draw = int(np.random.default_rng(episode_seed(seed + 10_007, k)).integers(2**31 - 1))
        ep = run_episode(env, policy, sample_scene(family, draw))
        successes.append(ep.success)
        returns.append(ep.ret)
    env.close()
    actor.train(was_training)
    actor.trunk.encoder.eval()
    return {
        "eval_success": float(np.mean(successes)),
        "eval_return": float(np.mean(returns)),
        "eval_family": family,
        "eval_episodes": episodes,
    }


@flush_denormals()
def train_online(
    learner: Learner,
    demos: FeatureReplay | None,
    out: Path,
    cfg: OnlineConfig,
    progress: bool = True,
) -> dict:
    from tqdm import tqdm

    from toolkit.sim.env import UavAvoidEnv

    actor, normalizer = learner.actor, learner.normalizer
    out.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(cfg.seed)
    noise = Noise(cfg, np.random.default_rng(cfg.seed + 1))
    # An episode of T steps takes T + 1 rows, so 2 * env_steps rows always suffice.
    probe = learner.rows(
        np.zeros((1, actor.cfg.stack, actor.cfg.height, actor.cfg.width), np.uint8)
    )
    online = FeatureReplay(2 * cfg.env_steps + 1, tuple(probe.shape[1:]), probe.dtype)
    env_steps = episode = 0
    last_ckpt = 0

    saved = ck.read_checkpoint(out)
    if saved is not None:
        tensors, meta = saved
        for name, module in learner.modules().items():
            module.load_state_dict(
                {k[len(name) + 1 :]: v for k, v in tensors.items() if k.startswith(name + ".")}
            )
        ck.restore_optimizer(learner.actor_opt, tensors, meta["actor_opt"], "aopt")
        ck.restore_optimizer(learner.critic_opt, tensors, meta["critic_opt"], "copt")
        online.load_state_dict({k[7:]: v for k, v in tensors.items() if k.startswith("online.")})
        ck.set_rng_state(rng, meta["rng"])
        ck.set_rng_state(noise.rng, meta["noise_rng"])
        torch.set_rng_state(tensors["torch_rng"])
        env_steps, episode, last_ckpt = meta["env_steps"], meta["episode"], meta["env_steps"]
        ck.truncate_metrics(out, env_steps)
    elif (out / ck.METRICS).exists():
        (out / ck.METRICS).unlink()

    def save_checkpoint():
        tensors = {
            f"{n}.{k}": v for n, m in learner.modules().items() for k, v in m.state_dict().items()
        }
        at, ameta = ck.optimizer_tensors(learner.actor_opt, "aopt")
        ct, cmeta = ck.optimizer_tensors(learner.critic_opt, "copt")
        tensors.update(at)
        tensors.update(ct)
        tensors.update({f"online.{k}": v for k, v in online.state_dict().items()})
        tensors["torch_rng"] = torch.get_rng_state()
        ck.write_checkpoint(
            out,
            tensors,
            {
                "env_steps": env_steps,
                "episode": episode,
                "actor_opt": ameta,
                "critic_opt": cmeta,
                "rng": ck.rng_state(rng),
                "noise_rng": ck.rng_state(noise.rng),
            },
        )

    env = UavAvoidEnv(family=cfg.family, max_episode_steps=cfg.max_episode_steps, camera=cfg.camera)
    bar = tqdm(
        total=cfg.env_steps, initial=env_steps, desc=out.name, unit="step", disable=not progress
    )
    n_demo = int(round(cfg.ddpg.batch_size * cfg.demo_ratio)) if demos is not None else 0
    next_eval = (env_steps // cfg.eval_every + 1) * cfg.eval_every
    # env_steps_per_s: this process's steps over its time outside evaluation.
    t0, steps0, eval_seconds = time.perf_counter(), env_steps, 0.0

    def held_out() -> dict:
        nonlocal eval_seconds
        start = time.perf_counter()
        row = evaluate(
            actor,
            normalizer,
            cfg.eval_family,
            cfg.eval_episodes,
            cfg.seed,
            cfg.max_episode_steps,
            cfg.camera,
        )
        eval_seconds += time.perf_counter() - start
        return row

    if env_steps == 0:
        ck.append_metrics(out, {"step": 0, **held_out()})
    while env_steps < cfg.env_steps:
        # -- one episode ------------------------------------------------------------------
        obs, _ = env.reset(seed=episode_seed(cfg.seed, episode))
        noise.reset()
        feats = [learner.rows(obs["image"][None])[0]]
        states, actions, rewards = [obs["state"]], [], []
        done = terminated = False
        ret = 0.0
        while not done:
            with torch.no_grad():
                stack = torch.stack([feats[max(0, len(feats) - 4 + i)] for i in range(4)])[None]
                state_n = normalizer(torch.from_numpy(obs["state"]))[None]
                a = act_from_rows(actor, stack, state_n)[0].numpy()
            action = np.clip(a + noise(), -1.0, 1.0).astype(np.float32)
            obs, reward, terminated, truncated, info = env.step(action)
            done = terminated or truncated
            feats.append(learner.rows(obs["image"][None])[0])
            states.append(obs["state"])
            actions.append(action)
            rewards.append(reward)
            ret += reward
            env_steps += 1
            bar.update(1)

            # -- learn ------------------------------------------------------------------
            batch = None
            if demos is None:
                if len(online) >= max(cfg.ddpg.batch_size, cfg.learning_starts):
                    batch = online.sample(rng, cfg.ddpg.batch_size)
            elif n_demo < cfg.ddpg.batch_size and len(online) >= cfg.ddpg.batch_size - n_demo:
                batch = online.sample(rng, cfg.ddpg.batch_size - n_demo)
                if n_demo:
                    batch = _cat(demos.sample(rng, n_demo), batch)
            else:  # demos only, until the online buffer can fill its share
                batch = demos.sample(rng, cfg.ddpg.batch_size)
            if batch is not None:
                bc_batch = (
                    demos.sample(rng, max(n_demo, 1))
                    if demos is not None and cfg.ddpg.bc_weight > 0
                    else None
                )
                learner.update(
                    batch,
                    update_actor=env_steps > cfg.actor_warmup,
                    bc_batch=bc_batch,
                )
            if env_steps >= next_eval or env_steps == cfg.env_steps:
                row = held_out()
                training = time.perf_counter() - t0 - eval_seconds
                row.update(
                    step=env_steps, env_steps_per_s=(env_steps - steps0) / max(training, 1e-9)
                )
                ck.append_metrics(out, row)
                bar.set_postfix(eval_success=f"{row['eval_success']:.2f}")
                next_eval += cfg.eval_every
            if env_steps >= cfg.env_steps:
                break
        online.add_episode(torch.stack(feats), states, actions, rewards, terminal=terminated)
        ck.append_metrics(
            out,
            {
                "step": env_steps,
                "episode": episode,
                "return": ret,
                "success": bool(info["success"]),
                "length": len(actions),
            },
        )
        episode += 1
        if env_steps - last_ckpt >= cfg.checkpoint_every or env_steps >= cfg.env_steps:
            save_checkpoint()
            last_ckpt = env_steps
    bar.close()
    env.close()
    save_run(out, learner)
    rows = [r for r in ck.read_metrics(out) if "eval_success" in r]
    return {
        "env_steps": env_steps,
        "episodes": episode,
        "final_eval_success": rows[-1]["eval_success"],
        "initial_eval_success": rows[0]["eval_success"],
        "replay_bytes_per_transition": online.bytes_per_transition(),
    }


def finetune(
    init: str | Path, dataset: str | Path, out: str | Path, cfg: OnlineConfig, progress: bool = True
) -> dict:
    from toolkit.agents.checkpoint import load_module

    init, out = Path(init), Path(out)
    actor, normalizer, init_config = load_actor(init)
    net = NetworkConfig.from_dict(init_config["network"])
    ck.require_kind(init, init_config, ("warmstart", *ck.ACTOR_RUNS), "finetune")
    kind = init_config["kind"]
    config = {
        "kind": "finetune",
        "init": str(init.resolve()),
        "dataset": str(Path(dataset).resolve()),
        "online": {**asdict(cfg), "ddpg": asdict(cfg.ddpg)},
        "network": net.to_dict(),
    }
    ck.check_same_config(out, config)
    torch.manual_seed(cfg.seed)
    critic = build_critic(actor, net)
    if kind == "warmstart":
        load_module(critic, init / "critic.safetensors")
        critic.trunk.encoder = actor.trunk.encoder
    # From a pretrain run the critic starts untrained: the naive baseline whose
    # "unlearning" dip the warm-start exists to avoid.
    learner = Learner(actor, critic, normalizer, cfg.ddpg, cfg.end_to_end)
    if kind == "warmstart":
        load_module(learner.critic_target, init / "critic_target.safetensors")
    store = FrameStore.load(dataset)
    demos = demo_replay(store, learner.store_rows(store), cfg.ddpg.gamma)
    if cfg.demo_ratio == 0:
        demos = None
    return train_online(learner, demos, out, cfg, progress)


def scratch(
    out: str | Path,
    cfg: OnlineConfig,
    net: NetworkConfig | None = None,
    normalizer: MinMaxNormalizer | None = None,
    progress: bool = True,
) -> dict:
    """The paper's DDPG from random initialisation: no demos; the frame encoder stays at its
    random initialisation unless `cfg.end_to_end`."""
    out = Path(out)
    net = net or NetworkConfig()
    cfg = OnlineConfig(
        **{
            **asdict(cfg),
            "ddpg": replace(cfg.ddpg, bc_weight=0.0),
            "demo_ratio": 0.0,
            "actor_warmup": 0,
        }
    )
    normalizer = normalizer or arena_normalizer()
    config = {
        "kind": "scratch",
        "online": {**asdict(cfg), "ddpg": asdict(cfg.ddpg)},
        "network": net.to_dict(),
    }
    ck.check_same_config(out, config)
    torch.manual_seed(cfg.seed)
    actor = Actor(net)
    critic = Critic(net)
    critic.trunk.encoder = actor.trunk.encoder
    learner = Learner(actor, critic, normalizer, cfg.ddpg, cfg.end_to_end)
    return train_online(learner, None, out, cfg, progress)
