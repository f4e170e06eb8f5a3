from dataclasses import replace

import numpy as np
import pytest
import torch
from safetensors.torch import load_file

from tests.agents.test_networks import SMALL
from toolkit.agents import load_policy
from toolkit.agents.bc import BCConfig, pretrain
from toolkit.agents.checkpoint import CheckpointError, read_metrics
from toolkit.agents.numerics import resolve_precision
from toolkit.agents.policy import load_actor
from toolkit.cli import main
from toolkit.sim.env import UavAvoidEnv


def _weights(run):
    return load_file(str(run / "actor.safetensors"))


def test_bc_overfits_a_tiny_dataset(tiny_dataset, tmp_path):
    cfg = BCConfig(steps=150, batch_size=16, lr=1e-3, val_fraction=0.0, eval_every=25, seed=0)
    pretrain(tiny_dataset, tmp_path / "run", cfg, SMALL, progress=False)
    rows = read_metrics(tmp_path / "run")
    assert rows[0]["train_loss"] > 10 * rows[-1]["train_loss"], rows
    assert (tmp_path / "run" / "loss_curve.png").exists()
    # "auto" depends on the CPU, so each row says what it resolved to
    assert {r["precision"] for r in rows} == {resolve_precision("auto")}


def test_same_seed_same_weights(tiny_dataset, tmp_path):
    cfg = BCConfig(steps=6, batch_size=8, eval_every=3, seed=4)
    pretrain(tiny_dataset, tmp_path / "a", cfg, SMALL, progress=False)
    pretrain(tiny_dataset, tmp_path / "b", cfg, SMALL, progress=False)
    wa, wb = _weights(tmp_path / "a"), _weights(tmp_path / "b")
    assert all(torch.equal(wa[k], wb[k]) for k in wa)
    pretrain(
        tiny_dataset,
        tmp_path / "c",
        BCConfig(steps=6, batch_size=8, eval_every=3, seed=5),
        SMALL,
        progress=False,
    )
    assert not all(torch.equal(wa[k], _weights(tmp_path / "c")[k]) for k in wa)


def test_resumed_run_equals_uninterrupted(tiny_dataset, tmp_path):
    full = BCConfig(
        steps=8, batch_size=8, eval_every=2, checkpoint_every=2, val_fraction=0.0, seed=1
    )
    pretrain(tiny_dataset, tmp_path / "full", full, SMALL, progress=False)
    # "Killed" after 4 steps: a run with steps=4 leaves exactly that checkpoint behind.
    part = tmp_path / "part"
    pretrain(tiny_dataset, part, BCConfig(**{**full.__dict__, "steps": 4}), SMALL, progress=False)
    import json

    cfg = json.loads((part / "config.json").read_text())
    cfg["bc"]["steps"] = 8
    (part / "config.json").write_text(json.dumps(cfg, indent=2))
    pretrain(tiny_dataset, part, full, SMALL, progress=False)
    wa, wb = _weights(tmp_path / "full"), _weights(part)
    assert all(torch.equal(wa[k], wb[k]) for k in wa)
    assert [r["step"] for r in read_metrics(part)] == [2, 4, 6, 8]
    for a, b in zip(read_metrics(tmp_path / "full"), read_metrics(part), strict=True):
        assert a["train_loss"] == b["train_loss"]


def test_save_load_is_exact_and_policy_caches_features(tiny_dataset, tmp_path):
    run = tmp_path / "run"
    pretrain(
        tiny_dataset, run, BCConfig(steps=4, batch_size=8, eval_every=2), SMALL, progress=False
    )
    actor, norm, _ = load_actor(run)
    saved = _weights(run)
    for k, v in actor.state_dict().items():
        assert torch.equal(v, saved[k])
    policy = load_policy(run)
    env = UavAvoidEnv()
    obs, _ = env.reset(seed=2)
    policy.reset()
    for _ in range(6):
        a = policy.act(obs)
        with torch.no_grad():
            ref = actor.eval()(
                torch.from_numpy(obs["image"])[None], torch.from_numpy(norm(obs["state"]))[None]
            )[0]
        np.testing.assert_allclose(a, ref.numpy(), atol=1e-6)
        assert a.shape == (3,) and a.dtype == np.float32
        obs, *_ = env.step(a)


def test_bad_runs_and_checkpoints(tiny_dataset, tmp_path, capsys):
    with pytest.raises(CheckpointError, match="no such run directory"):
        load_policy(tmp_path / "nope")
    run = tmp_path / "run"
    pretrain(
        tiny_dataset, run, BCConfig(steps=2, batch_size=8, eval_every=2), SMALL, progress=False
    )
    (run / "actor.safetensors").write_bytes(b"not safetensors")
    with pytest.raises(CheckpointError, match="corrupt weights"):
        load_policy(run)
    other = tmp_path / "other"
    wide = SMALL.__class__(**{**SMALL.to_dict(), "hidden": (64, 16)})
    pretrain(
        tiny_dataset, other, BCConfig(steps=2, batch_size=8, eval_every=2), wide, progress=False
    )
    (run / "actor.safetensors").write_bytes((other / "actor.safetensors").read_bytes())
    with pytest.raises(CheckpointError, match="has shape"):
        load_policy(run)
    with pytest.raises(CheckpointError, match="different config"):
        pretrain(
            tiny_dataset, run, BCConfig(steps=3, batch_size=8, eval_every=2), SMALL, progress=False
        )
    with pytest.raises(SystemExit) as exc:
        raise SystemExit(
            main(["pretrain", "--dataset", str(tmp_path / "missing"), "--out", str(tmp_path / "x")])
        )
    assert exc.value.code == 2 and "not a LeRobot v3 dataset" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("modes", "dodge", "loss"),
    [(1, 0.0, "mse"), (3, 0.0, "mse"), (1, 4.0, "mse"), (3, 4.0, "mse"), (1, 0.0, "l1"),
     (3, 4.0, "l1")],
)  # fmt: skip
def test_windowed_loss_equals_the_per_sample_loss(tiny_dataset, modes, dodge, loss):
    """Encoding each distinct frame once is only a speed-up: in fp32 with BatchNorm in eval
    mode the loss is the per-sample one, windows crossing episode starts included, with
    one action or several hypotheses, weighted or not, MSE or L1."""
    from toolkit.agents.losses import bc_loss, window_targets, windowed_bc_loss, windowed_losses
    from toolkit.agents.networks import Actor
    from toolkit.datasets.memory import FrameStore, MinMaxNormalizer, TransitionSampler

    store = FrameStore.load(tiny_dataset)
    sampler = TransitionSampler(store, seed=0)
    normalizer = MinMaxNormalizer.fit(store.states)
    torch.manual_seed(0)
    actor = Actor(replace(SMALL, modes=modes)).eval()
    starts = np.array([0, int(store.ends[0]) - 5, int(store.starts[1])])
    targets = window_targets(store, starts, 8)
    # Windows stop at their episode's last frame.
    assert len(targets) == 8 + 5 + 8
    assert np.all(store.episode_index[targets[8:13]] == 0)
    with torch.no_grad():
        fast = windowed_losses(actor, sampler, targets, normalizer, dodge=dodge, loss=loss).bc
        slow = bc_loss(actor, sampler.batch(targets), normalizer, dodge, loss)
        if not dodge and loss == "mse":
            assert torch.equal(fast, windowed_bc_loss(actor, sampler, targets, normalizer))
    torch.testing.assert_close(fast, slow, rtol=1e-6, atol=1e-7)


def test_windowed_mirror_equals_the_mirrored_per_sample_loss(tiny_dataset):
    """A mirrored window is the per-sample loss on the reflected batch (frames flipped,
    y of state and label negated), with plain and mirrored windows sharing frames; no
    flags set is the plain loss, and reflecting twice gives the batch back."""
    from toolkit.agents.losses import (
        bc_loss,
        mirrored,
        per_target,
        window_targets,
        windowed_losses,
    )
    from toolkit.agents.networks import Actor
    from toolkit.datasets.memory import FrameStore, MinMaxNormalizer, TransitionSampler

    store = FrameStore.load(tiny_dataset)
    sampler = TransitionSampler(store, seed=0)
    normalizer = MinMaxNormalizer.fit(store.states)
    torch.manual_seed(0)
    actor = Actor(SMALL).eval()
    starts = np.array([0, 2, int(store.starts[1])])  # the first two windows overlap
    targets = window_targets(store, starts, 4)
    batch = sampler.batch(targets)
    for per_window in ([True, False, True], [False] * 3, [True] * 3):
        flags = per_target(store, starts, 4, np.array(per_window))
        assert len(flags) == len(targets) and flags[:4].all() == per_window[0]
        with torch.no_grad():
            fast = windowed_losses(actor, sampler, targets, normalizer, mirror=flags).bc
            flipped = mirrored(batch, torch.from_numpy(flags))
            slow = bc_loss(actor, flipped, normalizer)
        torch.testing.assert_close(fast, slow, rtol=1e-6, atol=1e-7)
        if any(per_window):
            assert not torch.equal(flipped.image, batch.image)
            assert torch.equal(flipped.state[flags, 1], -batch.state[flags, 1])
            assert torch.equal(flipped.expert_action[flags, 1], -batch.expert_action[flags, 1])
    back = mirrored(
        mirrored(batch, torch.ones(len(targets), dtype=torch.bool)),
        torch.ones(len(targets), dtype=torch.bool),
    )
    assert all(torch.equal(a, b) for a, b in zip(back, batch, strict=True))


def test_pretrain_mirror_from_the_cli(tiny_dataset, tmp_path):
    """`--mirror` reaches training (other weights than the plain run's, on both the windowed
    and the per-sample path) and the run's config, which leaves it out when unset."""
    args = ["pretrain", "--dataset", str(tiny_dataset), "--steps", "4", "--batch-size", "8"]
    for window in ("4", "0"):
        plain, flip = tmp_path / f"plain-{window}", tmp_path / f"mirror-{window}"
        assert main([*args, "--window", window, "--out", str(plain)]) == 0
        assert main([*args, "--window", window, "--out", str(flip), "--mirror"]) == 0
        a, b = (load_actor(r)[2]["bc"] for r in (plain, flip))
        assert "mirror" not in a and b["mirror"] is True
        wp, wm = _weights(plain), _weights(flip)
        assert not all(torch.equal(wp[k], wm[k]) for k in wp)


def test_bad_bc_config_names_the_field():
    with pytest.raises(ValueError, match="BCConfig.precision"):
        BCConfig(precision="fp8")
    with pytest.raises(ValueError, match="BCConfig.window"):
        BCConfig(window=-1)
    with pytest.raises(ValueError, match="BCConfig.dodge_weight must be non-negative, got nan"):
        BCConfig(dodge_weight=float("nan"))


def test_pretrain_dodge_weight_from_the_cli(tiny_dataset, tmp_path, capsys):
    """The flag reaches the loss (other weights than the unweighted run's) and the run's
    config; unset, the config leaves it out, so runs made before it resume."""
    args = ["pretrain", "--dataset", str(tiny_dataset), "--steps", "4", "--batch-size", "8"]
    assert main([*args, "--out", str(tmp_path / "plain")]) == 0
    assert main([*args, "--out", str(tmp_path / "dodge"), "--dodge-weight", "4"]) == 0
    plain, dodge = (load_actor(tmp_path / r)[2]["bc"] for r in ("plain", "dodge"))
    assert "dodge_weight" not in plain and dodge["dodge_weight"] == 4.0
    wp, wd = _weights(tmp_path / "plain"), _weights(tmp_path / "dodge")
    assert not all(torch.equal(wp[k], wd[k]) for k in wp)
    with pytest.raises(SystemExit) as exc:
        raise SystemExit(main([*args, "--out", str(tmp_path / "x"), "--dodge-weight", "-1"]))
    err = capsys.readouterr().err.strip().splitlines()[-1]
    assert exc.value.code == 2
    assert err == "toolkit: error: --dodge-weight must be non-negative, got -1.0"


def test_pretrain_loss_from_the_cli(tiny_dataset, tmp_path, capsys):
    """`--loss l1` trains other weights than MSE from the same seed and is recorded (unset,
    the config leaves it out, so older runs resume); a loss it does not know exits 2 with
    one line."""
    args = ["pretrain", "--dataset", str(tiny_dataset), "--steps", "4", "--batch-size", "8"]
    assert main([*args, "--out", str(tmp_path / "mse")]) == 0
    assert main([*args, "--out", str(tmp_path / "l1"), "--loss", "l1"]) == 0
    mse, l1 = (load_actor(tmp_path / r)[2]["bc"] for r in ("mse", "l1"))
    assert "loss" not in mse and l1["loss"] == "l1"
    wm, wl = _weights(tmp_path / "mse"), _weights(tmp_path / "l1")
    assert not all(torch.equal(wm[k], wl[k]) for k in wm)
    from toolkit.agents.checkpoint import read_metrics

    row = read_metrics(tmp_path / "l1")[0]
    assert row["train_loss"] > 0 and row["val_loss"] > 0
    with pytest.raises(SystemExit) as exc:
        raise SystemExit(main([*args, "--out", str(tmp_path / "x"), "--loss", "huber"]))
    assert exc.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()[-1]
    assert "--loss: invalid choice: 'huber'" in err
    with pytest.raises(ValueError, match="BCConfig.loss must be one of mse, l1, got 'l2'"):
        BCConfig(loss="l2")


def test_pretrain_modes_from_the_cli_flies_the_top_hypothesis(tiny_dataset, tmp_path, capsys):
    run = tmp_path / "run"
    args = ["pretrain", "--dataset", str(tiny_dataset), "--out", str(run), "--steps", "4",
            "--batch-size", "8", "--modes", "3"]  # fmt: skip
    assert main(args) == 0
    actor, normalizer, config = load_actor(run)
    assert actor.cfg.modes == 3 and config["network"]["modes"] == 3
    # The validation loss is the flown action's MSE, whatever the number of hypotheses.
    from toolkit.agents.losses import action_mse
    from toolkit.datasets.memory import FrameStore, TransitionSampler

    store = FrameStore.load(tiny_dataset)
    batch = TransitionSampler(store, seed=0).batch(np.arange(6))
    with torch.no_grad():
        actions, scores = actor.hypotheses(actor.trunk(batch.image), normalizer(batch.state))
        flown = actor(batch.image, normalizer(batch.state))
        mse = action_mse(actor, batch, normalizer)
    torch.testing.assert_close(flown, actions[torch.arange(6), scores.argmax(1)])
    torch.testing.assert_close(mse, torch.mean((flown - batch.expert_action) ** 2))
    policy = load_policy(run)
    obs, _ = UavAvoidEnv(family="columns").reset(seed=0)
    assert policy.act(obs).shape == (3,)
    with pytest.raises(SystemExit) as exc:
        raise SystemExit(main([*args[:-1], "0"]))
    err = capsys.readouterr().err.strip().splitlines()[-1]
    assert exc.value.code == 2
    assert err == "toolkit: error: --modes must be a positive integer, got 0"


def test_pretrain_channels_from_the_cli_sets_the_frame_cnn(tiny_dataset, tmp_path, capsys):
    run = tmp_path / "run"
    args = ["pretrain", "--dataset", str(tiny_dataset), "--steps", "2", "--batch-size", "8"]
    assert main([*args, "--out", str(run), "--channels", "8,16"]) == 0
    actor, _, config = load_actor(run)
    assert actor.cfg.channels == (8, 16) and config["network"]["channels"] == [8, 16]
    convs = [m for m in actor.trunk.encoder.conv if isinstance(m, torch.nn.Conv2d)]
    assert [c.out_channels for c in convs] == [8, 16]
    obs, _ = UavAvoidEnv(family="columns").reset(seed=0)
    assert load_policy(run).act(obs).shape == (3,)
    bad = {
        "8,x": "argument --channels: expected comma-separated positive widths such as "
        "16,32,32,64, got '8,x'",
        "8,8,8,8,8,8,8,8": "--channels: 8 stride-2 layers are too many for 72x128 frames",
    }
    for text, message in bad.items():
        with pytest.raises(SystemExit) as exc:
            raise SystemExit(main([*args, "--out", str(tmp_path / "x"), "--channels", text]))
        assert exc.value.code == 2
        assert capsys.readouterr().err.strip().splitlines()[-1].endswith(message)
    # A continued run keeps its network, so a width would be silently ignored.
    init = ["--out", str(tmp_path / "y"), "--init", str(run), "--channels", "8,16"]
    assert main([*args, *init]) == 2
    assert "--init keeps its run's network" in capsys.readouterr().err
