"""Online DDPG: `toolkit finetune` (from a warm-started run, with a demo buffer) and
`toolkit scratch` (the paper's DDPG from random initialisation, no demos), one loop.

`train_online` reads top to bottom: each episode is flown by the shared loop
(`run_episode`) with the actor plus exploration noise; after every env step the learner
updates once from a `DemoMix` batch (critic only during the actor-frozen warm-up), and
now and then the policy is evaluated on a held-out family; the episode then goes into
the online buffer and a checkpoint is taken at episode boundaries. Episode k's scene
comes from `SeedSequence(seed, spawn_key=(k,))`, so a run resumed from its checkpoint
continues exactly as the uninterrupted run would have.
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
from toolkit.agents.ddpg import DDPGConfig, Learner, demo_replay
from toolkit.agents.exploration import NOISES, Explorer, Noise
from toolkit.agents.frames import require_world
from toolkit.agents.networks import Actor, Critic
from toolkit.agents.numerics import flush_denormals
from toolkit.agents.online_eval import episode_seed, evaluate
from toolkit.agents.policy import load_actor
from toolkit.agents.replay import DemoMix, FeatureReplay
from toolkit.agents.warmstart import build_critic, save_run
from toolkit.datasets.memory import FrameStore, MinMaxNormalizer
from toolkit.datasets.normalize import arena_normalizer
from toolkit.sim.camera import CAMERAS, DEFAULT_CAMERA, DEFAULT_IMAGE, IMAGES
from toolkit.sim.drone import DEFAULT_HFOV, DEFAULT_YAW, HFOV_RANGE, YAWS, DroneConfig
from toolkit.sim.families import FAMILIES, seeded_scene
from toolkit.sim.rollout import run_episode
from toolkit.utils.errors import ConfigError, require_choice, require_int, require_range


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
    camera: str = DEFAULT_CAMERA  # as the demos were rendered: training and its evaluations
    image: str = DEFAULT_IMAGE  # the frames the policy sees (finetune takes its init's)
    hfov_deg: float = DEFAULT_HFOV  # ... through a camera this wide (finetune: its init's)
    yaw: str = DEFAULT_YAW  # ... pointed so (finetune: its init's)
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
            require_int(self, name, 1)
        require_int(self, "seed", 0)
        for name in ("family", "eval_family"):
            require_choice(self, name, FAMILIES)
        if not 0 <= self.demo_ratio <= 1:
            raise ConfigError(f"OnlineConfig.demo_ratio must be in [0, 1], got {self.demo_ratio!r}")
        require_choice(self, "noise", NOISES)
        require_choice(self, "camera", CAMERAS)
        require_choice(self, "image", IMAGES)
        require_range(self, "hfov_deg", *HFOV_RANGE)
        require_choice(self, "yaw", YAWS)
        if not (math.isfinite(self.noise_sigma) and self.noise_sigma >= 0):
            raise ConfigError(f"OnlineConfig.noise_sigma must be >= 0, got {self.noise_sigma!r}")
        if self.actor_warmup < 0 or self.learning_starts < 0:
            raise ConfigError(
                "OnlineConfig.actor_warmup and OnlineConfig.learning_starts must be >= 0"
            )


def settings(cfg: OnlineConfig) -> dict:
    """`cfg` as a run config records it: the field of view and the yaw absent at their
    defaults, so runs from before they existed still resume."""
    out = {**asdict(cfg), "ddpg": asdict(cfg.ddpg)}
    if cfg.hfov_deg == DEFAULT_HFOV:
        del out["hfov_deg"]
    if cfg.yaw == DEFAULT_YAW:
        del out["yaw"]
    return out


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

    out.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(cfg.seed)
    noise = Noise(cfg.noise, cfg.noise_sigma, cfg.ou_theta, np.random.default_rng(cfg.seed + 1))
    explorer = Explorer(learner, noise)
    net = learner.actor.cfg
    probe = learner.rows(np.zeros((1, net.stack, net.height, net.width), np.uint8))
    # An episode of T steps takes T + 1 rows, so 2 * env_steps rows always suffice.
    online = FeatureReplay(2 * cfg.env_steps + 1, tuple(probe.shape[1:]), probe.dtype)
    replay = DemoMix(online, demos, cfg.demo_ratio, cfg.ddpg.batch_size, cfg.learning_starts)
    state = ck.TrainingState(
        learner.modules(),
        {"aopt": learner.actor_opt, "copt": learner.critic_opt},
        {"rng": rng, "noise_rng": noise.rng},
        {"online": online},
    )
    meta = state.restore(out) or {"step": 0, "episode": 0}
    env_steps, episode = meta["step"], meta["episode"]
    last_ckpt = env_steps
    # env_steps_per_s: this process's steps over its time outside evaluation.
    t0, steps0, eval_seconds = time.perf_counter(), env_steps, 0.0

    def held_out() -> dict:
        nonlocal eval_seconds
        start = time.perf_counter()
        row = evaluate(
            learner.actor,
            learner.normalizer,
            cfg.eval_family,
            cfg.eval_episodes,
            cfg.seed,
            cfg.max_episode_steps,
            cfg.camera,
            cfg.image,
            cfg.hfov_deg,
            cfg.yaw,
        )
        eval_seconds += time.perf_counter() - start
        return row

    if env_steps == 0:
        ck.append_metrics(out, {"step": 0, **held_out()})
    env = UavAvoidEnv(
        family=cfg.family,
        max_episode_steps=cfg.max_episode_steps,
        camera=cfg.camera,
        image=cfg.image,
        yaw=cfg.yaw,
        drone=DroneConfig(camera_hfov_deg=cfg.hfov_deg),
    )
    bar = tqdm(
        total=cfg.env_steps, initial=env_steps, desc=out.name, unit="step", disable=not progress
    )
    next_eval = (env_steps // cfg.eval_every + 1) * cfg.eval_every
    trace: list[tuple] = []  # (state, action, reward) of each step of the episode in flight

    def learn(obs, action, reward, terminated, truncated, info) -> None:
        """After each env step: keep it, update once, evaluate when due."""
        nonlocal env_steps, next_eval
        trace.append((obs["state"], action, reward))
        env_steps += 1
        bar.update(1)
        batch = replay.sample(rng)
        if batch is not None:
            bc_batch = replay.demo_batch(rng) if cfg.ddpg.bc_weight > 0 else None
            learner.update(batch, update_actor=env_steps > cfg.actor_warmup, bc_batch=bc_batch)
        if env_steps >= next_eval or env_steps == cfg.env_steps:
            row = held_out()
            training = time.perf_counter() - t0 - eval_seconds
            row.update(step=env_steps, env_steps_per_s=(env_steps - steps0) / max(training, 1e-9))
            ck.append_metrics(out, row)
            bar.set_postfix(eval_success=f"{row['eval_success']:.2f}")
            next_eval += cfg.eval_every

    while env_steps < cfg.env_steps:
        scene = seeded_scene(cfg.family, episode_seed(cfg.seed, episode))
        trace.clear()
        ep = run_episode(env, explorer, scene, learn, max_steps=cfg.env_steps - env_steps)
        explorer.observe(ep.final_obs)  # the last observation has a row, no transition
        states, actions, rewards = zip(*trace, strict=True)
        online.add_episode(
            torch.stack(explorer.rows),
            [*states, ep.final_obs["state"]],
            actions,
            rewards,
            terminal=ep.terminated,
        )
        ck.append_metrics(
            out,
            {
                "step": env_steps,
                "episode": episode,
                "return": ep.ret,
                "success": ep.success,
                "length": ep.steps,
            },
        )
        episode += 1
        if env_steps - last_ckpt >= cfg.checkpoint_every or env_steps >= cfg.env_steps:
            state.save(out, env_steps, episode=episode)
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
    require_world(net.frame, init, "finetune")
    view = ck.run_image(init_config), ck.run_hfov(init_config), ck.run_yaw(init_config)
    cfg = replace(cfg, image=view[0], hfov_deg=view[1], yaw=view[2])
    kind = init_config["kind"]
    config = {
        "kind": "finetune",
        "init": str(init.resolve()),
        "dataset": str(Path(dataset).resolve()),
        "online": settings(cfg),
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
        "online": settings(cfg),
        "network": net.to_dict(),
    }
    ck.check_same_config(out, config)
    torch.manual_seed(cfg.seed)
    actor = Actor(net)
    critic = Critic(net)
    critic.trunk.encoder = actor.trunk.encoder
    learner = Learner(actor, critic, normalizer, cfg.ddpg, cfg.end_to_end)
    return train_online(learner, None, out, cfg, progress)
