"""Network configuration, checked on construction (each bad value is named)."""

from __future__ import annotations

from dataclasses import asdict, dataclass

from toolkit.agents.frames import FRAMES
from toolkit.sim.drone import FRAME_STACK
from toolkit.utils.errors import ConfigError


@dataclass(frozen=True)
class NetworkConfig:
    """The actor/critic of the paper's Fig. 4: a per-frame CNN, a GRU over the 4 frames,
    the max-min normalised state joined after it, then tanh layers."""

    stack: int = FRAME_STACK
    height: int = 72
    width: int = 128
    state_dim: int = 9
    action_dim: int = 3
    channels: tuple[int, ...] = (16, 32, 32, 64)  # conv widths, each with stride 2
    feature_dim: int = 256  # per-frame feature from the CNN
    gru_hidden: int = 256
    hidden: tuple[int, ...] = (256, 128)  # tanh layers after the GRU
    use_gru: bool = True  # False: frames stacked as channels (the ablation)
    critic_layernorm: bool = False  # off in the paper
    final_init: float = 3e-4  # U[-a, a] for the last layers (pixel case)
    # Action hypotheses with a score each (Agile Autonomy's multi-hypothesis head): the
    # expert passes an obstacle on either side, and one MSE output averages the two. On
    # our consistent labels 3 flew worse than 1 (docs/probe_v20.md).
    modes: int = 1
    # "world" (the env's) or "velocity": state and action turned to the horizontal
    # velocity's heading, near the turning camera's (toolkit/agents/frames.py)
    frame: str = "world"

    def __post_init__(self) -> None:
        for name in (
            "stack",
            "height",
            "width",
            "state_dim",
            "action_dim",
            "feature_dim",
            "gru_hidden",
            "modes",
        ):
            value = getattr(self, name)
            if not isinstance(value, int) or value <= 0:
                raise ConfigError(f"NetworkConfig.{name} must be a positive integer, got {value!r}")
        for name in ("channels", "hidden"):
            value = tuple(getattr(self, name))
            if not value or any(not isinstance(v, int) or v <= 0 for v in value):
                raise ConfigError(f"NetworkConfig.{name} must be positive integers, got {value!r}")
            object.__setattr__(self, name, value)
        if self.frame not in FRAMES:
            raise ConfigError(f"NetworkConfig.frame must be one of {FRAMES}, got {self.frame!r}")
        if not self.final_init > 0:
            raise ConfigError(f"NetworkConfig.final_init must be positive, got {self.final_init!r}")
        if self.height >> len(self.channels) < 1 or self.width >> len(self.channels) < 1:
            raise ConfigError(
                f"NetworkConfig.channels: {len(self.channels)} stride-2 layers are too many "
                f"for {self.height}x{self.width} frames"
            )

    def to_dict(self) -> dict:
        d = asdict(self)
        d["channels"], d["hidden"] = list(self.channels), list(self.hidden)
        if self.modes == 1:  # absent, so runs from before hypotheses still resume
            del d["modes"]
        if self.frame == "world":  # likewise for runs from before frames
            del d["frame"]
        return d

    @classmethod
    def from_dict(cls, d: dict) -> NetworkConfig:
        known = set(cls.__dataclass_fields__)
        unknown = sorted(set(d) - known)
        if unknown:
            raise ConfigError(f"NetworkConfig: unknown field {unknown[0]!r}")
        return cls(**{k: tuple(v) if isinstance(v, list) else v for k, v in d.items()})
