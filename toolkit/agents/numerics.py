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


CPUINFO = Path("/proc/cpuinfo")


def native_bf16() -> bool:
    """Whether this CPU runs bf16 matmuls natively (AVX512-BF16 or AMX; Linux only)."""
    try:
        flags = CPUINFO.read_text()
    except OSError:  # not Linux: assume not
        return False
    return "avx512_bf16" in flags or "amx_bf16" in flags


def resolve_precision(precision: str) -> str:
    """bf16 where the CPU runs it natively (AVX512-BF16 / AMX), else fp32. Asked for bf16
    on a CPU without them, it trains in bf16 as asked but warns: oneDNN then emulates it,
    and the windowed BC step ran at 0.10 of fp32's rate on a 2-core AVX2 EPYC
    (`toolkit bench`'s `agents/bc_bf16_vs_fp32`)."""
    if precision == "auto":
        return "bf16" if native_bf16() else "fp32"
    if precision == "bf16" and not native_bf16():
        warnings.warn(EMULATED, RuntimeWarning, stacklevel=2)
    return precision


EMULATED = (
    "--precision bf16 on a CPU without AVX512-BF16 or AMX: bf16 is emulated here and trains "
    "several times slower than fp32 (`--precision auto` picks fp32 on this CPU)"
)
