"""`toolkit ensemble RUN... --out DIR`: several trained actors as one policy that flies
the mean of their commands.

Runs that differ in their seeds or last training rounds may err on different unseen
scenes; averaging their commands trades K times the forward passes for less of that
variance (probe v12: three DAgger chains from one policy flew 76% held-out as an
ensemble, their best member alone 78%). DIR is a self-contained run: each member's
weights, normaliser and config are copied under DIR/members/K, so `load_policy(DIR)` and
`toolkit eval --policy DIR` take it as they take one actor.

`toolkit steer RUN --gain G --out DIR` wraps one run the same way: its commands' part
across the direction to the goal is scaled by G. `toolkit fence RUN --out DIR` wraps it so
that its commands never fly it out of the scene's bounds (`policy.fence`).
"""

from __future__ import annotations

import json
import math
import shutil
from pathlib import Path

from toolkit.agents import checkpoint as ck
from toolkit.agents.policy import ENSEMBLE, FENCED, STEERED, load_actor
from toolkit.sim.drone import FENCE_MARGIN, FENCE_RATE
from toolkit.utils.errors import ConfigError

MEMBER_FILES = ("actor.safetensors", ck.NORMALIZER, ck.CONFIG)


def make_ensemble(runs: list[str | Path], out: str | Path) -> Path:
    """Copy the member runs into `out` and write its config; every member must load and
    see the same kind of frames."""
    if len(runs) < 2:
        raise ConfigError(f"an ensemble needs at least 2 runs, got {len(runs)}")
    return write_members(runs, out, {"kind": ENSEMBLE}, "ensemble")


def make_steered(run: str | Path, gain: float, out: str | Path) -> Path:
    """`run` as a policy whose commands steer `gain` times as hard across the goal's
    direction (`policy.SteeredPolicy`), self-contained in `out` as an ensemble is."""
    if not (math.isfinite(gain) and gain > 0):
        raise ConfigError(f"--gain must be positive, got {gain!r}")
    return write_members([run], out, {"kind": STEERED, "gain": gain}, "steer")


def make_fenced(
    run: str | Path, out: str | Path, margin: float = FENCE_MARGIN, rate: float = FENCE_RATE
) -> Path:
    """`run` as a policy held inside the scene's bounds (`policy.FencedPolicy`): each
    axis's speed toward a face at most `rate` (1/s) times the distance to `margin` (m)
    short of it."""
    if not (math.isfinite(margin) and margin >= 0):
        raise ConfigError(f"--margin must be >= 0, got {margin!r}")
    if not (math.isfinite(rate) and rate > 0):
        raise ConfigError(f"--rate must be positive, got {rate!r}")
    return write_members([run], out, {"kind": FENCED, "margin": margin, "rate": rate}, "fence")


def write_members(runs: list[str | Path], out: str | Path, config: dict, what: str) -> Path:
    """Copy actor runs under out/members/K and write `config` with their paths, their
    sources and the kind of frames they all see (`what` names the command in errors)."""
    out, runs = Path(out), [Path(r) for r in runs]
    views = set()
    for run in runs:
        _, _, run_config = load_actor(run)  # a missing or broken run fails here, in one line
        ck.require_kind(run, run_config, ck.ACTOR_RUNS, what)
        views.add((ck.run_image(run_config), ck.run_hfov(run_config), ck.run_yaw(run_config)))
    if len(views) > 1:
        seen = ", ".join(
            f"{image} {hfov:g} degrees across, yaw {yaw}" for image, hfov, yaw in sorted(views)
        )
        raise ConfigError(f"{what} members see through different cameras: {seen}")
    config = {**config, "members": [], "sources": [str(r.resolve()) for r in runs]}
    config |= ck.view_entries(*views.pop())
    for k, run in enumerate(runs):
        member = Path("members") / str(k)
        (out / member).mkdir(parents=True, exist_ok=True)
        for name in MEMBER_FILES:
            shutil.copyfile(run / name, out / member / name)
        config["members"].append(str(member))
    (out / ck.CONFIG).write_text(json.dumps(config, indent=2) + "\n")
    return out
