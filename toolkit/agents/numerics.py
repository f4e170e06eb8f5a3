"""CPU floating-point settings for the training loops."""

from __future__ import annotations

import warnings
from contextlib import contextmanager
from pathlib import Path

import torch


@contextmanager
def flush_denormals():
    """Flush denormal floats to zero while training (usable as a decorator).

    Gradients through saturated tanh and GRU gates underflow into denormals, and CPU
    matmuls on them run ~20x slower: a DDPG update measured 2.6 s instead of 0.14 s on
    this machine. Flushing them changes values only below 1.2e-38."""
    torch.set_flush_denormal(True)
    try:
        with warnings.catch_warnings():  # numpy notices the flag when it next builds finfo
            warnings.filterwarnings("ignore", message="The value of the smallest subnormal")
            yield
    finally:
        torch.set_flush_denormal(False)


def resolve_precision(precision: str) -> str:
    """bf16 where the CPU runs it natively (AVX512-BF16 / AMX), else fp32."""
    if precision != "auto":
        return precision
    try:
        flags = Path("/proc/cpuinfo").read_text()
    except OSError:  # not Linux: stay exact
        return "fp32"
    return "bf16" if ("avx512_bf16" in flags or "amx_bf16" in flags) else "fp32"
