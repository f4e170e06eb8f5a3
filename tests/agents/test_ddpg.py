import copy
import json

import numpy as np
import pytest
import torch
from safetensors.torch import load_file

from tests.agents.test_networks import SMALL
from toolkit.agents import checkpoint as ck
from toolkit.agents import load_policy
from toolkit.agents.bc import BCConfig, pretrain
from toolkit.agents.ddpg import DDPGConfig, Learner, act_from_rows, demo_replay, soft_update
from toolkit.agents.networks import Actor
from toolkit.agents.online import OnlineConfig, finetune, scratch
from toolkit.agents.replay import FeatureReplay, discounted_returns
from toolkit.agents.warmstart import WarmstartConfig, build_critic, warmstart
from toolkit.datasets.memory import FrameStore, MinMaxNormalizer

FAST = DDPGConfig(batch_size=32)
# Wide enough for the critic to reach the demos' returns in a few hundred updates.
MID = SMALL.__class__(
    **{**SMALL.to_dict(), "feature_dim": 64, "gru_hidden": 64, "hidden": (64, 32)}
)


@pytest.fixture(scope="module")
def bc_run(tiny_dataset, tmp_path_factory):
    run = tmp_path_factory.mktemp("bc") / "bc"
    pretrain(
        tiny_dataset,
        run,
        BCConfig(steps=30, batch_size=16, lr=1e-3, eval_every=10),
        MID,
        progress=False,
    )
    return run


@pytest.fixture(scope="module")
def ws_run(tiny_dataset, bc_run, tmp_path_factory):
    run = tmp_path_factory.mktemp("ws") / "ws"
    warmstart(
        tiny_dataset,
        bc_run,
        run,
        WarmstartConfig(steps=800, eval_every=200, val_fraction=0.25),
        progress=False,
    )
    return run


def _learner(store, seed=0, cfg=FAST, net=SMALL, end_to_end=False):
    torch.manual_seed(seed)
    actor = Actor(net)
    norm = MinMaxNormalizer.fit(store.states)
    learner = Learner(actor, build_critic(actor, net), norm, cfg, end_to_end)
    return learner, demo_replay(store, learner.store_rows(store), cfg.gamma)


def test_soft_update_arithmetic():
    a, b = torch.nn.Linear(3, 2), torch.nn.Linear(3, 2)
    before = copy.deepcopy(a.state_dict())
    soft_update(a, b, 0.25)
    for k, v in a.state_dict().items():
        torch.testing.assert_close(
            v, 0.75 * before[k] + 0.25 * b.state_dict()[k], rtol=0, atol=1e-7
        )
    soft_update(a, b, 1.0)
    for k, v in a.state_dict().items():
        assert torch.equal(v, b.state_dict()[k])


def test_ddpg_update_lowers_td_error_on_a_fixed_batch(tiny_dataset):
    store = FrameStore.load(tiny_dataset)
    learner, demos = _learner(store, cfg=DDPGConfig(batch_size=64, mc_lower_bound=False, tau=0.001))
    batch = demos.sample(np.random.default_rng(0), 64)
    before = float(learner.critic_loss(batch).detach())
    for _ in range(30):
        learner.update(batch)
    after = float(learner.critic_loss(batch).detach())
    assert after < 0.5 * before, (before, after)


def test_frozen_encoder_and_optimised_parameters(tiny_dataset):
    store = FrameStore.load(tiny_dataset)
    learner, demos = _learner(store)
    enc = copy.deepcopy(learner.actor.trunk.encoder.state_dict())
    gru = copy.deepcopy(learner.actor.trunk.gru.state_dict())
    for _ in range(3):
        learner.update(demos.sample(np.random.default_rng(1), 32))
    for k, v in learner.actor.trunk.encoder.state_dict().items():
        assert torch.equal(v, enc[k])  # BatchNorm statistics included
    assert any(not torch.equal(v, gru[k]) for k, v in learner.actor.trunk.gru.state_dict().items())
    assert learner.critic.trunk.encoder is learner.actor.trunk.encoder


@pytest.mark.parametrize("use_gru", [True, False])
def test_end_to_end_trains_the_encoders_from_frames_in_replay(tiny_dataset, use_gru):
    store = FrameStore.load(tiny_dataset)
    net = SMALL.__class__(**{**SMALL.to_dict(), "use_gru": use_gru})
    learner, demos = _learner(store, net=net, end_to_end=True)
    assert demos.feats.dtype == torch.uint8 and demos.feats.shape[1:] == (72, 128)
    first = store.episode(0)
    assert np.array_equal(demos.feats[: first.stop - first.start].numpy(), store.frames[first])
    actor_enc = learner.actor.trunk.encoder
    assert learner.critic.trunk.encoder is not actor_enc  # each learns its own
    before = {n: copy.deepcopy(m.trunk.encoder.state_dict()) for n, m in learner.modules().items()}
    rng = np.random.default_rng(1)
    for _ in range(3):
        learner.update(demos.sample(rng, 16))
    for name in ("actor", "critic"):
        enc = learner.modules()[name].trunk.encoder.state_dict()
        weight = next(k for k in enc if k.endswith("conv.0.weight"))
        assert not torch.equal(enc[weight], before[name][weight]), name
        stats = [k for k in enc if "running" in k]  # BatchNorm keeps its statistics
        assert stats and all(torch.equal(enc[k], before[name][k]) for k in stats)
    # One frame per row plus a few scalars: still under 1.1 frames per transition.
    assert 72 * 128 < demos.bytes_per_transition() < 1.1 * 72 * 128


def test_same_seed_same_weights_after_updates(tiny_dataset):
    store = FrameStore.load(tiny_dataset)
    states = []
    for _ in range(2):
        learner, demos = _learner(store, seed=7)
        rng = np.random.default_rng(3)
        for _ in range(5):
            learner.update(demos.sample(rng, 32))
        states.append({k: v.clone() for k, v in learner.critic.state_dict().items()})
    assert all(torch.equal(states[0][k], states[1][k]) for k in states[0])


@pytest.mark.parametrize("end_to_end", [False, True])
def test_actor_step_leaves_the_critic_alone_and_matches_the_unfrozen_step(tiny_dataset, end_to_end):
    store = FrameStore.load(tiny_dataset)
    cfg = DDPGConfig(batch_size=16, bc_weight=0.4, anchor_weight=1.0)
    ours, demos = _learner(store, seed=5, cfg=cfg, end_to_end=end_to_end)
    ref, _ = _learner(store, seed=5, cfg=cfg, end_to_end=end_to_end)
    rng = np.random.default_rng(2)
    b, demo = demos.sample(rng, 16), demos.sample(rng, 16)
    ours.update(b, bc_batch=demo)
    critic_grads = {
        n: p.grad.clone() for n, p in ours.critic.named_parameters() if p.grad is not None
    }
    # the reference: the same step with the critic's gradients flowing (and thrown away)
    loss = ref.critic_loss(b)
    ref.critic_opt.zero_grad(set_to_none=True)
    loss.backward()
    ref.critic_opt.step()
    expected = {n: p.grad.clone() for n, p in ref.critic.named_parameters() if p.grad is not None}
    actor_loss = ref.actor_loss(b, demo)
    ref.actor_opt.zero_grad(set_to_none=True)
    actor_loss.backward()
    ref.actor_opt.step()
    assert critic_grads.keys() == expected.keys() and critic_grads
    for n, g in critic_grads.items():  # the critic's own gradients only: none from -Q
        assert torch.equal(g, expected[n]), n
    for mine, theirs in zip(ours.actor.parameters(), ref.actor.parameters(), strict=True):
        torch.testing.assert_close(mine, theirs, rtol=0, atol=1e-7)
    assert all(p.requires_grad for p in ours.critic_params)  # thawed for the next step


def test_replay_stores_each_frame_once():
    replay = FeatureReplay(20, (4,))
    feats = torch.arange(6, dtype=torch.float32)[:, None].repeat(1, 4)
    replay.add_episode(
        feats,
        np.zeros((6, 9)),
        np.zeros((5, 3)),
        np.arange(5.0),
        terminal=True,
        mc_returns=discounted_returns(np.arange(5.0), 0.5),
    )
    assert len(replay) == 5 and replay.size == 6
    b = replay.batch(np.array([0, 4]))
    np.testing.assert_array_equal(b.feats[:, :, 0].numpy(), [[0, 0, 0, 0], [1, 2, 3, 4]])
    np.testing.assert_array_equal(b.next_feats[:, -1, 0].numpy(), [1, 5])
    np.testing.assert_array_equal(b.terminal.numpy(), [0, 1])
    assert b.mc_return[1] == 4.0 and b.mc_return[0] == pytest.approx(
        0 + 0.5 * 1 + 0.25 * 2 + 0.125 * 3 + 4 / 16
    )
    # Features + state + action + scalars per transition, well under one 72x128 frame.
    assert replay.bytes_per_transition() < 1.1 * 72 * 128


def test_warmstart_calibration(ws_run):
    result = json.loads((ws_run / "calibration.json").read_text())
    assert result["mean_mc_return"] > 0
    rows = ck.read_metrics(ws_run)
    errors = [abs(r["q_over_mc"] - 1) for r in rows]
    assert errors[-1] < errors[0]  # Q climbs from ~0 toward the demos' returns
    assert result["calibration_error"] < 0.1, result  # the target
    assert rows[-1]["step"] == 800 and (ws_run / "calibration.png").exists()
    for name in ("actor", "critic", "critic_target", "actor_target"):
        assert (ws_run / f"{name}.safetensors").exists()


def test_finetune_and_scratch_run_end_to_end(tiny_dataset, ws_run, tmp_path):
    cfg = OnlineConfig(
        env_steps=150,
        eval_every=75,
        eval_episodes=1,
        actor_warmup=50,
        checkpoint_every=50,
        learning_starts=32,
        ddpg=FAST,
    )
    r = finetune(ws_run, tiny_dataset, tmp_path / "ft", cfg, progress=False)
    assert r["env_steps"] == 150 and r["replay_bytes_per_transition"] < 1.1 * 72 * 128
    rows = ck.read_metrics(tmp_path / "ft")
    assert [x["step"] for x in rows if "eval_success" in x] == [0, 75, 150]
    assert sum(x["length"] for x in rows if "episode" in x) == 150
    policy = load_policy(tmp_path / "ft")
    assert policy.act(
        {"image": np.zeros((4, 72, 128), np.uint8), "state": np.zeros(9, np.float32)}
    ).shape == (3,)
    r = scratch(tmp_path / "sc", cfg, net=SMALL, progress=False)
    assert r["env_steps"] == 150
    assert json.loads((tmp_path / "sc" / "config.json").read_text())["online"]["demo_ratio"] == 0.0


def test_actor_is_frozen_during_warmup(tiny_dataset, ws_run, tmp_path):
    cfg = OnlineConfig(env_steps=40, eval_every=40, eval_episodes=1, actor_warmup=40, ddpg=FAST)
    finetune(ws_run, tiny_dataset, tmp_path / "ft", cfg, progress=False)
    a0, a1 = (
        load_file(str(ws_run / "actor.safetensors")),
        load_file(str(tmp_path / "ft" / "actor.safetensors")),
    )
    assert all(torch.equal(a0[k], a1[k]) for k in a0)
    c0, c1 = (
        load_file(str(ws_run / "critic.safetensors")),
        load_file(str(tmp_path / "ft" / "critic.safetensors")),
    )
    assert not all(torch.equal(c0[k], c1[k]) for k in c0)


def test_resumed_online_run_equals_uninterrupted(tiny_dataset, ws_run, tmp_path, monkeypatch):
    cfg = OnlineConfig(
        env_steps=120,
        eval_every=60,
        eval_episodes=1,
        actor_warmup=20,
        checkpoint_every=30,
        ddpg=FAST,
    )
    finetune(ws_run, tiny_dataset, tmp_path / "full", cfg, progress=False)

    real = ck.write_checkpoint
    calls = []

    def crash_after_first(*args, **kwargs):
        real(*args, **kwargs)
        calls.append(1)
        raise KeyboardInterrupt("simulated kill")

    monkeypatch.setattr(ck, "write_checkpoint", crash_after_first)
    with pytest.raises(KeyboardInterrupt):
        finetune(ws_run, tiny_dataset, tmp_path / "part", cfg, progress=False)
    monkeypatch.setattr(ck, "write_checkpoint", real)
    finetune(ws_run, tiny_dataset, tmp_path / "part", cfg, progress=False)
    for name in ("actor", "critic", "critic_target"):
        a = load_file(str(tmp_path / "full" / f"{name}.safetensors"))
        b = load_file(str(tmp_path / "part" / f"{name}.safetensors"))
        assert all(torch.equal(a[k], b[k]) for k in a), name

    def rows(run):  # timing is the one field allowed to differ
        return [
            {k: v for k, v in r.items() if k != "env_steps_per_s"} for r in ck.read_metrics(run)
        ]

    assert calls == [1]
    assert rows(tmp_path / "full") == rows(tmp_path / "part")


def test_bad_online_config():
    with pytest.raises(ValueError, match="noise must be one of"):
        OnlineConfig(noise="pink")
    with pytest.raises(ValueError, match="OnlineConfig.camera must be one of gl, raycast"):
        OnlineConfig(camera="pinhole")
    with pytest.raises(ValueError, match="demo_ratio"):
        OnlineConfig(demo_ratio=1.5)
    with pytest.raises(ValueError, match="eval_family"):
        OnlineConfig(eval_family="cones")
    with pytest.raises(ValueError, match="gamma"):
        DDPGConfig(gamma=0)


def test_no_gru_ablation_with_a_layernorm_critic(tiny_dataset, tmp_path):
    net = SMALL.__class__(**{**SMALL.to_dict(), "use_gru": False})
    pretrain(tiny_dataset, tmp_path / "bc", BCConfig(steps=4, batch_size=8), net, progress=False)
    warmstart(
        tiny_dataset,
        tmp_path / "bc",
        tmp_path / "ws",
        WarmstartConfig(steps=6, eval_every=3, val_fraction=0.25, ddpg=FAST),
        progress=False,
        critic_layernorm=True,
    )
    config = json.loads((tmp_path / "ws" / "config.json").read_text())["network"]
    assert config["use_gru"] is False and config["critic_layernorm"] is True
    critic = load_file(str(tmp_path / "ws" / "critic.safetensors"))
    assert not any("gru" in k for k in critic)
    # The head is Linear, LayerNorm, Tanh, ...: a LayerNorm has a 1-d weight at index 1.
    assert critic["head.1.weight"].ndim == 1
    cfg = OnlineConfig(
        env_steps=30, eval_every=30, eval_episodes=1, actor_warmup=10, ddpg=DDPGConfig(batch_size=8)
    )
    r = finetune(tmp_path / "ws", tiny_dataset, tmp_path / "ft", cfg, progress=False)
    assert r["env_steps"] == 30
    # Frozen whole-stack features in replay, one per frame: far under a frame each.
    assert r["replay_bytes_per_transition"] < 0.2 * 72 * 128
    a0 = load_file(str(tmp_path / "ws" / "actor.safetensors"))
    a1 = load_file(str(tmp_path / "ft" / "actor.safetensors"))
    assert all(torch.equal(a0[k], a1[k]) for k in a0 if k.startswith("trunk."))  # frozen
    assert not all(torch.equal(a0[k], a1[k]) for k in a0 if k.startswith("head."))


def test_scratch_end_to_end_trains_its_random_encoder(tmp_path):
    cfg = OnlineConfig(
        env_steps=40,
        eval_every=40,
        eval_episodes=1,
        learning_starts=8,
        max_episode_steps=10,  # replay takes whole episodes
        end_to_end=True,
        seed=5,
        ddpg=DDPGConfig(batch_size=8),
    )
    scratch(tmp_path / "sc", cfg, net=SMALL, progress=False)
    torch.manual_seed(5)
    init = Actor(SMALL).state_dict()
    trained = load_file(str(tmp_path / "sc" / "actor.safetensors"))
    assert not torch.equal(
        trained["trunk.encoder.conv.0.weight"], init["trunk.encoder.conv.0.weight"]
    )
    assert json.loads((tmp_path / "sc" / "config.json").read_text())["online"]["end_to_end"]


def test_bc_term_pulls_the_actor_toward_the_demos(tiny_dataset):
    store = FrameStore.load(tiny_dataset)
    learner, demos = _learner(store, cfg=DDPGConfig(batch_size=64, actor_lr=1e-3, bc_weight=1.0))
    batch = demos.sample(np.random.default_rng(0), 64)

    def mse():
        s = learner.normalizer(batch.state)
        with torch.no_grad():
            return float(
                torch.mean((act_from_rows(learner.actor, batch.feats, s) - batch.action) ** 2)
            )

    before = mse()
    for _ in range(40):
        learner.update(batch, bc_batch=batch)
    assert mse() < 0.5 * before


def test_anchor_holds_the_actor_near_its_start_on_the_states_it_learns_on(tiny_dataset):
    store = FrameStore.load(tiny_dataset)
    rng = np.random.default_rng(0)
    drift = {}
    for weight in (0.0, 100.0):
        cfg = DDPGConfig(batch_size=64, actor_lr=1e-3, anchor_weight=weight)
        learner, demos = _learner(store, cfg=cfg)
        start = {k: v.clone() for k, v in learner.actor.state_dict().items()}
        batch = demos.sample(rng, 64)
        s = learner.normalizer(batch.state)
        with torch.no_grad():
            a0 = act_from_rows(learner.actor, batch.feats, s)
        for _ in range(40):
            learner.update(batch)
        with torch.no_grad():
            drift[weight] = float(
                torch.mean((act_from_rows(learner.actor, batch.feats, s) - a0) ** 2)
            )
        # The anchor is the starting actor and stays it: a resumed run rebuilds the same one.
        assert (learner.anchor is None) == (weight == 0)
        for k, v in learner.anchor.state_dict().items() if learner.anchor else ():
            assert torch.equal(v, start[k]), k
    assert drift[100.0] < 0.2 * drift[0.0]


def test_finetune_from_a_pretrain_run_starts_a_fresh_critic(tiny_dataset, bc_run, tmp_path):
    cfg = OnlineConfig(env_steps=20, eval_every=20, eval_episodes=1, actor_warmup=0, ddpg=FAST)
    finetune(bc_run, tiny_dataset, tmp_path / "naive", cfg, progress=False)
    config = json.loads((tmp_path / "naive" / "config.json").read_text())
    assert config["init"].endswith("bc")
    with pytest.raises(ck.CheckpointError, match="finetune starts from"):
        finetune(tmp_path / "naive", tiny_dataset, tmp_path / "again", cfg, progress=False)


@pytest.mark.parametrize("use_gru", [True, False])
@pytest.mark.parametrize("end_to_end", [False, True])
def test_replay_rows_reproduce_the_networks_on_frame_stacks(tiny_dataset, use_gru, end_to_end):
    store = FrameStore.load(tiny_dataset)
    net = SMALL.__class__(**{**SMALL.to_dict(), "use_gru": use_gru})
    learner, demos = _learner(store, net=net, end_to_end=end_to_end)
    rows = np.array([0, 1, 2, 5])  # episode 0 starts at row and frame 0
    b = demos.batch(rows)
    images = torch.from_numpy(store.frames[store.stack_indices(rows)])
    state = learner.normalizer(b.state)
    actor = learner.actor.eval()
    with torch.no_grad():
        torch.testing.assert_close(act_from_rows(actor, b.feats, state), actor(images, state))
        online = learner.rows(store.frames[store.stack_indices(rows)])
        torch.testing.assert_close(
            online, demos.feats[torch.from_numpy(rows)]
        )  # batch sizes differ
