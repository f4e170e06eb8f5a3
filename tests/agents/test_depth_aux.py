"""The auxiliary depth head: its targets, its alignment check, and BC with it."""

import json

import numpy as np
import pytest
import torch
from safetensors.torch import load_file

from tests.agents.test_networks import SMALL
from tests.conftest import TINY
from toolkit.agents.bc import BCConfig, pretrain
from toolkit.agents.checkpoint import read_metrics
from toolkit.agents.depth_aux import DepthAuxConfig, depth_targets, pooled_inverse_depth
from toolkit.agents.policy import load_actor
from toolkit.collect.collector import CollectConfig, collect
from toolkit.datasets.memory import FrameStore
from toolkit.utils.errors import ConfigError


@pytest.fixture(scope="module")
def tiny_depth(tmp_path_factory):
    """The tiny dataset's four flights again, rendered as depth."""
    out = tmp_path_factory.mktemp("depth") / "tiny-depth"
    collect(CollectConfig(episodes=4, image="depth", **TINY), out, progress=False)
    return out


def test_pooled_inverse_depth_keeps_each_cells_nearest_point():
    frames = np.zeros((2, 72, 128), dtype=np.uint8)
    frames[0, 10, 20] = 200  # cell (1, 2) at 8-pixel cells
    frames[0, 11, 21] = 50  # the same cell, farther: the max wins
    frames[1, 71, 127] = 255  # the last cell
    cells = pooled_inverse_depth(frames, 8, chunk=1).reshape(2, 9, 16)
    assert cells.shape == (2, 9, 16)
    want = torch.zeros(2, 9, 16)
    want[0, 1, 2], want[1, 8, 15] = 200 / 255, 1.0
    torch.testing.assert_close(cells, want)
    assert pooled_inverse_depth(frames, 5).shape == (2, 15 * 26)  # partial cells count


def test_targets_are_the_depth_frames_of_the_same_flights(tiny_dataset, tiny_depth):
    gray = FrameStore.load(tiny_dataset)
    targets = depth_targets(gray, DepthAuxConfig(str(tiny_depth)))
    depth = FrameStore.load(tiny_depth)
    assert targets.shape == (len(gray), 9 * 16)
    # Each target is its own frame's pooled depth, not the gray frame's.
    k = len(gray) // 2
    torch.testing.assert_close(targets[k], pooled_inverse_depth(depth.frames[k : k + 1], 8)[0])
    assert not torch.equal(targets[k], pooled_inverse_depth(gray.frames[k : k + 1], 8)[0])


def test_other_flights_or_gray_frames_are_refused(tiny_dataset, tiny_depth, tmp_path):
    gray = FrameStore.load(tiny_dataset)
    with pytest.raises(ConfigError, match="holds gray frames, not depth"):
        depth_targets(gray, DepthAuxConfig(str(tiny_dataset)))
    fewer = tmp_path / "fewer"
    collect(CollectConfig(episodes=2, image="depth", **TINY), fewer, progress=False)
    with pytest.raises(ConfigError, match="not the same flights"):
        depth_targets(gray, DepthAuxConfig(str(fewer)))
    with pytest.raises(ConfigError, match="DepthAuxConfig.weight"):
        DepthAuxConfig(str(tiny_depth), weight=0.0)
    with pytest.raises(ConfigError, match="DepthAuxConfig.pool"):
        DepthAuxConfig(str(tiny_depth), pool=0)
    # The head reads per-frame encodings: no frames-as-channels network, no window-free BC.
    nogru = SMALL.__class__(**{**SMALL.__dict__, "use_gru": False})
    with pytest.raises(ConfigError, match="needs gray frames, the GRU"):
        pretrain(tiny_dataset, tmp_path / "x", BCConfig(steps=1), nogru, False,
                 depth_aux=DepthAuxConfig(str(tiny_depth)))  # fmt: skip


def test_bc_with_the_depth_head_learns_depth_and_saves_a_plain_actor(
    tiny_dataset, tiny_depth, tmp_path
):
    cfg = BCConfig(steps=60, batch_size=16, lr=1e-3, val_fraction=0.0, eval_every=10, seed=0)
    aux = DepthAuxConfig(str(tiny_depth), weight=1.0)
    run = tmp_path / "aux"
    pretrain(tiny_dataset, run, cfg, SMALL, progress=False, depth_aux=aux)
    rows = read_metrics(run)
    assert all("depth_loss" in r for r in rows)
    assert rows[-1]["depth_loss"] < 0.5 * rows[0]["depth_loss"], rows
    assert json.loads((run / "config.json").read_text())["depth_aux"] == aux.to_dict()
    # The actor's weights hold no head and load as any BC run's, but the head changed them.
    weights = load_file(str(run / "actor.safetensors"))
    plain = tmp_path / "plain"
    pretrain(tiny_dataset, plain, cfg, SMALL, progress=False)
    assert set(weights) == set(load_file(str(plain / "actor.safetensors")))
    other = load_file(str(plain / "actor.safetensors"))
    assert not all(torch.equal(weights[k], other[k]) for k in weights)
    assert "depth_loss" not in read_metrics(plain)[0]
    actor, _, _ = load_actor(run)
    assert actor.cfg == SMALL


def test_resumed_depth_aux_run_equals_uninterrupted(tiny_dataset, tiny_depth, tmp_path):
    """The head and its optimiser are checkpointed with the actor."""
    full = BCConfig(steps=6, batch_size=8, eval_every=2, checkpoint_every=2, val_fraction=0.0)
    aux = DepthAuxConfig(str(tiny_depth))
    pretrain(tiny_dataset, tmp_path / "full", full, SMALL, progress=False, depth_aux=aux)
    part = tmp_path / "part"
    pretrain(tiny_dataset, part, BCConfig(**{**full.__dict__, "steps": 4}), SMALL, False,
             depth_aux=aux)  # fmt: skip
    cfg = json.loads((part / "config.json").read_text())
    cfg["bc"]["steps"] = 6
    (part / "config.json").write_text(json.dumps(cfg, indent=2))
    pretrain(tiny_dataset, part, full, SMALL, progress=False, depth_aux=aux)
    wa, wb = (load_file(str(r / "actor.safetensors")) for r in (tmp_path / "full", part))
    assert all(torch.equal(wa[k], wb[k]) for k in wa)
    depth_losses = [[r["depth_loss"] for r in read_metrics(r)] for r in (tmp_path / "full", part)]
    assert depth_losses[0] == depth_losses[1]


def test_cli_depth_aux(tiny_dataset, tiny_depth, tmp_path, cli_error, capsys):
    from toolkit.cli import main

    run = tmp_path / "cli"
    argv = ["pretrain", "--dataset", str(tiny_dataset), "--out", str(run), "--steps", "2",
            "--depth-aux", str(tiny_depth), "--depth-weight", "0.5"]  # fmt: skip
    assert main(argv) == 0
    assert json.loads((run / "config.json").read_text())["depth_aux"]["weight"] == 0.5
    assert [r["step"] for r in read_metrics(run)] == [2] and "depth_loss" in read_metrics(run)[0]
    capsys.readouterr()  # cli_error wants the error line alone
    err = cli_error([*argv[:4], str(tmp_path / "bad"), *argv[5:8], str(tiny_dataset)])
    assert "not depth" in err
