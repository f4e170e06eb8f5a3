"""Agent throughput: BC and DDPG updates against a bare forward/backward of the same
networks on a fixed batch (the ratio is what sampling, targets and bookkeeping cost),
env steps/s while fine-tuning (evaluation excluded), replay memory per transition in
frames, what end-to-end training costs against cached features, and whether bf16
autocast pays on this CPU.

Each ours/bare pair runs interleaved, repeat by repeat, so machine noise hits both alike,
and everything runs under the same denormal flushing as training."""

from __future__ import annotations

import copy
import shutil
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np
import torch

from toolkit.agents.checkpoint import read_metrics
from toolkit.agents.configuration import NetworkConfig
from toolkit.agents.ddpg import (
    DDPGConfig,
    Learner,
    act_from_rows,
    demo_replay,
    encode_frames,
    q_from_rows,
)
from toolkit.agents.losses import bc_loss, window_targets, windowed_bc_loss
from toolkit.agents.networks import Actor, training_layout
from toolkit.agents.numerics import flush_denormals, resolve_precision
from toolkit.agents.online import OnlineConfig, train_online
from toolkit.agents.warmstart import build_critic
from toolkit.collect.collector import CollectConfig, collect
from toolkit.datasets.memory import FrameStore, MinMaxNormalizer, TransitionSampler


def _rate(fn, batch: int, seconds: float, repeats: int) -> float:
    fn()
    return statistics.median(_rate_once(fn, batch, seconds) for _ in range(repeats))


def _interleaved(ours, bare, batch: int, seconds: float, repeats: int) -> tuple[float, float]:
    """Median samples/s of `ours` and of `bare`, measured in alternation."""
    ours(), bare()
    a, b = [], []
    for _ in range(repeats):
        a.append(_rate_once(ours, batch, seconds))
        b.append(_rate_once(bare, batch, seconds))
    return statistics.median(a), statistics.median(b)


def _rate_once(fn, batch: int, seconds: float) -> float:
    n, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        fn()
        n += batch
    return n / (time.perf_counter() - t0)


def _counted_rate(fn, seconds: float) -> float:
    """Samples/s of `fn`, which returns how many samples it processed."""
    fn()
    n, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        n += fn()
    return n / (time.perf_counter() - t0)


@flush_denormals()
def run(quick: bool = False) -> list[dict]:
    seconds, repeats = (1.0, 3) if quick else (3.0, 5)
    tmp = Path(tempfile.mkdtemp(prefix="bench_agents_"))
    try:
        collect(
            CollectConfig(episodes=4, family="spheres", block_size=4), tmp / "ds", progress=False
        )
        store = FrameStore.load(tmp / "ds")
        norm = MinMaxNormalizer.fit(store.states)
        net = NetworkConfig()
        torch.manual_seed(0)

        # -- BC: our step (sample, normalise, forward, backward, Adam) vs a fixed batch.
        actor = Actor(net)
        opt = torch.optim.Adam(actor.parameters(), lr=1e-4)
        sampler = TransitionSampler(store, seed=0)
        bc_batch = 64
        fixed = sampler.sample(bc_batch)
        fixed_state = norm(fixed.state)

        def bare_bc():
            loss = torch.mean((actor(fixed.image, fixed_state) - fixed.action) ** 2)
            opt.zero_grad(set_to_none=True)
            loss.backward()
            opt.step()

        def our_bc():
            loss = bc_loss(actor, sampler.sample(bc_batch), norm)
            opt.zero_grad(set_to_none=True)
            loss.backward()
            opt.step()

        bc_ours, bc_bare = _interleaved(our_bc, bare_bc, bc_batch, seconds, repeats)

        # -- BC as `toolkit pretrain` trains: 16 windows of 4 frames, each distinct frame
        # encoded once, channels-last conv weights, in the precision `--precision auto`
        # picks (bf16 autocast only where the CPU runs it natively; emulated it is slower
        # than fp32); against the per-sample fp32 step in the default layout, interleaved.
        # The per-sample step on a channels-last copy separates what the layout buys from
        # what the windows buy.
        precision = resolve_precision("auto")

        def windowed_step(bf16: bool):
            model = training_layout(copy.deepcopy(actor))
            model_opt = torch.optim.Adam(model.parameters(), lr=1e-4)

            def step():
                starts = sampler.indices[sampler.rng.integers(0, len(sampler.indices), 16)]
                targets = window_targets(store, starts, 4)
                with torch.autocast("cpu", dtype=torch.bfloat16, enabled=bf16):
                    loss = windowed_bc_loss(model, sampler, targets, norm)
                model_opt.zero_grad(set_to_none=True)
                loss.backward()
                model_opt.step()
                return len(targets)

            return step

        fast_bc = windowed_step(precision == "bf16")

        lean = training_layout(copy.deepcopy(actor))
        lean_opt = torch.optim.Adam(lean.parameters(), lr=1e-4)

        def lean_bc():
            loss = bc_loss(lean, sampler.sample(bc_batch), norm)
            lean_opt.zero_grad(set_to_none=True)
            loss.backward()
            lean_opt.step()
            return bc_batch

        fast_rates, slow_rates, lean_rates = [], [], []
        for _ in range(repeats):  # interleaved, so machine noise hits all alike
            fast_rates.append(_counted_rate(fast_bc, seconds))
            slow_rates.append(_counted_rate(lambda: (our_bc(), bc_batch)[1], seconds))
            lean_rates.append(_counted_rate(lean_bc, seconds))

        def ratio(a: list[float], b: list[float]) -> float:
            return statistics.median(x / y for x, y in zip(a, b, strict=True))

        fast_over_slow = ratio(fast_rates, slow_rates)

        # -- The windowed step in bf16 autocast against fp32, interleaved: > 1 where the CPU
        # runs bf16 natively (what `auto` bets on), < 1 where it is emulated.
        bf16_bc, fp32_bc = windowed_step(True), windowed_step(False)
        bf16_rates, fp32_rates = [], []
        for _ in range(repeats):
            bf16_rates.append(_counted_rate(bf16_bc, seconds))
            fp32_rates.append(_counted_rate(fp32_bc, seconds))
        bf16_gain = ratio(bf16_rates, fp32_rates)
        layout_gain = ratio(lean_rates, slow_rates)
        windows_gain = ratio(fast_rates, lean_rates)

        # -- DDPG on cached features at B=256.
        cfg = DDPGConfig()
        learner = Learner(actor, build_critic(actor, net), norm, cfg)
        demos = demo_replay(store, encode_frames(actor, store.frames), cfg.gamma)
        rng = np.random.default_rng(0)
        fixed_fb = demos.sample(rng, cfg.batch_size)
        fixed_y = learner.td_target(fixed_fb)

        def bare_ddpg():  # the same networks' forward/backward, nothing else
            s = norm(fixed_fb.state)
            q = q_from_rows(learner.critic, fixed_fb.feats, s, fixed_fb.action)
            loss = torch.mean((q - fixed_y) ** 2)
            learner.critic_opt.zero_grad(set_to_none=True)
            loss.backward()
            learner.critic_opt.step()
            a = act_from_rows(learner.actor, fixed_fb.feats, s)
            actor_loss = -q_from_rows(learner.critic, fixed_fb.feats, s, a).mean()
            learner.actor_opt.zero_grad(set_to_none=True)
            actor_loss.backward()
            learner.actor_opt.step()

        ddpg_ours, ddpg_bare = _interleaved(
            lambda: learner.update(demos.sample(rng, cfg.batch_size)),
            bare_ddpg,
            cfg.batch_size,
            seconds,
            repeats,
        )

        # -- End-to-end (frames in replay, encoders learn) against cached features, B=32:
        # what the `--end-to-end` switch costs per update on this machine.
        small = DDPGConfig(batch_size=32)
        e2e_actor = Actor(net)
        e2e = Learner(e2e_actor, build_critic(e2e_actor, net), norm, small, end_to_end=True)
        e2e_demos = demo_replay(store, e2e.store_rows(store), small.gamma)
        e2e_rate = _rate(
            lambda: e2e.update(e2e_demos.sample(rng, 32)), 32, seconds, max(1, repeats - 2)
        )
        cached_rate = _rate(lambda: learner.update(demos.sample(rng, 32)), 32, seconds, repeats)

        # -- A short fine-tune: env steps/s with one update per step, and replay size.
        online = OnlineConfig(
            env_steps=60 if quick else 200, eval_every=10**6, eval_episodes=1, actor_warmup=0
        )
        result = train_online(learner, demos, tmp / "ft", online, progress=False)
        env_rate = [r for r in read_metrics(tmp / "ft") if "env_steps_per_s" in r][-1][
            "env_steps_per_s"
        ]
        frame_bytes = store.frames[0].nbytes
        replay_frames = result["replay_bytes_per_transition"] / frame_bytes
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return [
        {"name": "agents/bc_bare_b64", "value": bc_bare, "unit": "samples/s"},
        {"name": "agents/bc_b64", "value": bc_ours, "unit": "samples/s"},
        {"name": "agents/bc_vs_bare", "value": bc_ours / bc_bare, "unit": "ratio", "target": 0.85},
        {
            "name": "agents/bc_fast_b64",
            "value": statistics.median(fast_rates),
            "unit": f"samples/s ({precision})",
        },
        {
            "name": "agents/bc_fast_vs_per_sample",
            "value": fast_over_slow,
            "unit": "ratio",
            "target": 4.0,
        },
        {"name": "agents/bc_channels_last", "value": layout_gain, "unit": "ratio"},
        {"name": "agents/bc_bf16_vs_fp32", "value": bf16_gain, "unit": "ratio"},
        {"name": "agents/bc_windows_same_layout", "value": windows_gain, "unit": "ratio"},
        {"name": "agents/ddpg_bare_b256", "value": ddpg_bare, "unit": "samples/s"},
        {"name": "agents/ddpg_b256", "value": ddpg_ours, "unit": "samples/s"},
        {
            "name": "agents/ddpg_vs_bare",
            "value": ddpg_ours / ddpg_bare,
            "unit": "ratio",
            "target": 0.85,
        },
        {"name": "agents/ddpg_end_to_end_b32", "value": e2e_rate, "unit": "samples/s"},
        {
            "name": "agents/end_to_end_vs_cached_b32",
            "value": e2e_rate / cached_rate,
            "unit": "ratio",
        },
        {"name": "agents/finetune_env_steps", "value": env_rate, "unit": "steps/s"},
        {
            "name": "agents/replay_frames_per_transition",
            "value": replay_frames,
            "unit": "ratio",
            "max": 1.1,
        },
    ]


if __name__ == "__main__":
    for row in run():
        print(row)
