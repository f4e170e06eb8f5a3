"""Run directories: `config.json`, weights as `*.safetensors` (never pickle), the
normalisation stats, `metrics.jsonl`, and a resumable `checkpoint/` written atomically.

Every trainer resumes the same way: it names what a checkpoint must hold in a
`TrainingState` (modules, optimizers, numpy generators, replay buffers), calls
`restore(run)` once before its loop and `save(run, step=..., **meta)` at its checkpoints.
"""

from __future__ import annotations

import json
import os
import shutil
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

import numpy as np
import torch
from safetensors import SafetensorError
from safetensors.torch import load_file, save_file

from toolkit.datasets.normalize import MinMaxNormalizer
from toolkit.sim.drone import DEFAULT_HFOV, DEFAULT_IMAGE, DEFAULT_YAW
from toolkit.utils.jsonio import read_json

CONFIG = "config.json"
METRICS = "metrics.jsonl"
NORMALIZER = "normalizer.safetensors"
CHECKPOINT = "checkpoint"


class CheckpointError(ValueError):
    """A run directory or weights file that cannot be used; the message says why."""


def save_module(module: torch.nn.Module, path: Path) -> None:
    state = {k: v.detach().contiguous().cpu() for k, v in module.state_dict().items()}
    save_file(state, str(path))


def _read_tensors(path: Path, what: str) -> dict[str, torch.Tensor]:
    if not path.exists():
        raise CheckpointError(f"{path}: missing")
    try:
        return load_file(str(path))
    except (SafetensorError, OSError) as e:
        raise CheckpointError(f"{path}: corrupt {what} ({e})") from None


def load_module(module: torch.nn.Module, path: Path) -> None:
    """Load weights exactly; wrong names or shapes are one-line errors."""
    state = _read_tensors(path, "weights")
    own = module.state_dict()
    missing = sorted(set(own) - set(state))
    unexpected = sorted(set(state) - set(own))
    if missing or unexpected:
        what = f"missing {missing[0]!r}" if missing else f"unexpected {unexpected[0]!r}"
        raise CheckpointError(f"{path}: does not fit this network ({what})")
    for k, v in state.items():
        if v.shape != own[k].shape:
            raise CheckpointError(
                f"{path}: {k} has shape {tuple(v.shape)}, the network wants {tuple(own[k].shape)}"
            )
    module.load_state_dict(state, strict=True)


def optimizer_tensors(opt: torch.optim.Optimizer, prefix: str) -> tuple[dict, dict]:
    """An optimizer's state as flat tensors plus JSON-able hyper-parameters."""
    sd = opt.state_dict()
    tensors = {}
    for pid, st in sd["state"].items():
        for k, v in st.items():
            tensors[f"{prefix}.{pid}.{k}"] = torch.as_tensor(v).clone()
    return tensors, {"param_groups": sd["param_groups"]}


def restore_optimizer(opt: torch.optim.Optimizer, tensors: dict, meta: dict, prefix: str) -> None:
    state: dict = {}
    for key, v in tensors.items():
        if not key.startswith(prefix + "."):
            continue
        _, pid, name = key.split(".", 2)
        state.setdefault(int(pid), {})[name] = v
    opt.load_state_dict({"state": state, "param_groups": meta["param_groups"]})


def write_checkpoint(run: Path, tensors: dict[str, torch.Tensor], meta: dict) -> None:
    """Replace `run/checkpoint` whole or not at all (tmp dir, then rename)."""
    tmp = run / f"{CHECKPOINT}.tmp"
    shutil.rmtree(tmp, ignore_errors=True)
    tmp.mkdir(parents=True)
    # Clones: modules may share tensors (the critic reuses the actor's frozen encoder).
    save_file(
        {k: v.detach().clone().contiguous() for k, v in tensors.items()},
        str(tmp / "state.safetensors"),
    )
    (tmp / "meta.json").write_text(json.dumps(meta))
    old = run / f"{CHECKPOINT}.old"
    shutil.rmtree(old, ignore_errors=True)
    if (run / CHECKPOINT).exists():
        os.replace(run / CHECKPOINT, old)
    os.replace(tmp, run / CHECKPOINT)
    shutil.rmtree(old, ignore_errors=True)


def read_checkpoint(run: Path) -> tuple[dict, dict] | None:
    path = run / CHECKPOINT
    if not path.exists() and (run / f"{CHECKPOINT}.old").exists():
        path = run / f"{CHECKPOINT}.old"  # a crash between the two renames
    if not path.exists():
        return None
    try:
        return load_file(str(path / "state.safetensors")), json.loads(
            (path / "meta.json").read_text()
        )
    except (SafetensorError, OSError, json.JSONDecodeError) as e:
        raise CheckpointError(
            f"{path}: corrupt checkpoint ({e}); remove it to start over"
        ) from None


class Stateful(Protocol):
    def state_dict(self) -> dict[str, torch.Tensor]: ...

    def load_state_dict(self, state: dict[str, torch.Tensor]) -> Any: ...


def _prefixed(tensors: dict[str, torch.Tensor], name: str) -> dict[str, torch.Tensor]:
    return {k[len(name) + 1 :]: v for k, v in tensors.items() if k.startswith(name + ".")}


@dataclass
class TrainingState:
    """What a run must save to resume bit for bit. `modules` and `buffers` (anything with
    `state_dict`/`load_state_dict` of tensors) and `optimizers` are saved under their
    names; `rngs` are numpy generators; torch's global generator always comes along."""

    modules: dict[str, Stateful] = field(default_factory=dict)
    optimizers: dict[str, torch.optim.Optimizer] = field(default_factory=dict)
    rngs: dict[str, np.random.Generator] = field(default_factory=dict)
    buffers: dict[str, Stateful] = field(default_factory=dict)

    def save(self, run: Path, step: int, **meta) -> None:
        """Checkpoint at progress `step` (metrics rows past it are dropped on resume)."""
        tensors = {
            f"{name}.{k}": v
            for name, m in {**self.modules, **self.buffers}.items()
            for k, v in m.state_dict().items()
        }
        optimizers = {}
        for name, opt in self.optimizers.items():
            opt_tensors, optimizers[name] = optimizer_tensors(opt, name)
            tensors.update(opt_tensors)
        tensors["torch_rng"] = torch.get_rng_state()
        rngs = {name: rng.bit_generator.state for name, rng in self.rngs.items()}
        meta = {**meta, "step": step, "optimizers": optimizers, "rngs": rngs}
        write_checkpoint(run, tensors, meta)

    def restore(self, run: Path) -> dict | None:
        """Load the last checkpoint into the state and return its meta, or None when the
        run starts fresh (its stale metrics are then removed)."""
        saved = read_checkpoint(run)
        if saved is None:
            (run / METRICS).unlink(missing_ok=True)
            return None
        tensors, meta = saved
        for name, m in {**self.modules, **self.buffers}.items():
            try:
                m.load_state_dict(_prefixed(tensors, name))
            except RuntimeError:  # saved by another version of the network
                raise CheckpointError(
                    f"{run / CHECKPOINT}: {name} does not fit this network; remove the "
                    "checkpoint to start over"
                ) from None
        for name, opt in self.optimizers.items():
            restore_optimizer(opt, tensors, meta["optimizers"][name], name)
        for name, rng in self.rngs.items():
            rng.bit_generator.state = meta["rngs"][name]
        torch.set_rng_state(tensors["torch_rng"])
        truncate_metrics(run, meta["step"])
        return meta


def save_normalizer(run: Path, normalizer: MinMaxNormalizer) -> None:
    save_file(
        {k: torch.from_numpy(v) for k, v in normalizer.state_dict().items()},
        str(run / NORMALIZER),
    )


def load_normalizer(run: Path) -> MinMaxNormalizer:
    state = _read_tensors(run / NORMALIZER, "normaliser")
    return MinMaxNormalizer.from_state_dict({k: v.numpy() for k, v in state.items()})


def append_metrics(run: Path, row: dict) -> None:
    with open(run / METRICS, "a") as f:
        f.write(json.dumps(row) + "\n")


def truncate_metrics(run: Path, step: int) -> None:
    """Drop rows past `step`: they belong to work a crash threw away."""
    path = run / METRICS
    if not path.exists():
        return
    rows = [
        line for line in path.read_text().splitlines() if line and json.loads(line)["step"] <= step
    ]
    path.write_text("".join(r + "\n" for r in rows))


def read_metrics(run: Path) -> list[dict]:
    path = Path(run) / METRICS
    if not path.exists():
        return []
    return [json.loads(line) for line in path.read_text().splitlines() if line]


def read_config(run: Path) -> dict:
    run = Path(run)
    if not run.is_dir():
        raise CheckpointError(f"{run}: no such run directory")
    path = run / CONFIG
    if not path.exists():
        raise CheckpointError(f"{run}: no {CONFIG}; not a toolkit run")
    return read_json(path, CheckpointError)


def _view(config: dict, key: str, online_key: str, default):
    # Actor runs record their view at the top; finetune and scratch runs in their settings.
    return config.get(key, config.get("online", {}).get(online_key, default))


def run_image(config: dict) -> str:
    """The kind of frames a run's policy sees: "gray", or "depth" when its config says so."""
    return _view(config, "image", "image", DEFAULT_IMAGE)


def run_hfov(config: dict) -> float:
    """The horizontal field of view (degrees) of the camera a run's policy sees through."""
    return float(_view(config, "camera_hfov_deg", "hfov_deg", DEFAULT_HFOV))


def run_yaw(config: dict) -> str:
    """Where a run's policy's camera points: "goal" (held), or "velocity" (turned toward
    the commanded velocity)."""
    return _view(config, "yaw", "yaw", DEFAULT_YAW)


def view_entries(image: str, hfov_deg: float, yaw: str = DEFAULT_YAW) -> dict:
    """A run config's record of the camera its policy sees through: each entry absent at
    its default, so runs from before it existed still resume."""
    entries: dict = {} if yaw == DEFAULT_YAW else {"yaw": yaw}
    if image != DEFAULT_IMAGE:
        entries["image"] = image
    if hfov_deg != DEFAULT_HFOV:
        entries["camera_hfov_deg"] = float(hfov_deg)
    return entries


# What each stage may start from: run kinds whose actor it takes over.
ACTOR_RUNS = ("bc", "dagger")


def require_kind(run: Path, config: dict, kinds: tuple[str, ...], stage: str) -> None:
    """One line naming what `stage` wanted when given a run of another kind."""
    kind = config.get("kind")
    if kind not in kinds:
        wanted = " or ".join(f"a {k!r} run" for k in kinds)
        raise CheckpointError(f"{run}: {stage} starts from {wanted}, this is a {kind!r} run")


def check_same_config(run: Path, config: dict) -> None:
    """A run directory may only be resumed with the config it was started with."""
    path = run / CONFIG
    if path.exists():
        old = read_config(run)
        if old != config:
            diff = sorted(k for k in set(old) | set(config) if old.get(k) != config.get(k))
            raise CheckpointError(
                f"{run}: was started with a different config ({', '.join(diff)}); use a new --out"
            )
    else:
        run.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(config, indent=2))
