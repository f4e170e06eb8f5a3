"""Which precision training resolves to, by CPU, and the warning for emulated bf16."""

from __future__ import annotations

import warnings

import pytest

from toolkit.agents import numerics


@pytest.fixture
def cpu_flags(monkeypatch, tmp_path):
    """Point numerics at a fake /proc/cpuinfo holding the given flags."""

    def use(*flags: str) -> None:
        info = tmp_path / "cpuinfo"
        info.write_text("model name\t: test\nflags\t\t: fpu sse2 avx2 " + " ".join(flags) + "\n")
        monkeypatch.setattr(numerics, "CPUINFO", info)

    return use


@pytest.mark.parametrize("flag", ["avx512_bf16", "amx_bf16"])
def test_auto_trains_bf16_where_the_cpu_has_it(cpu_flags, flag):
    cpu_flags(flag)
    assert numerics.native_bf16()
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no warning on a CPU that runs bf16
        assert numerics.resolve_precision("auto") == "bf16"
        assert numerics.resolve_precision("bf16") == "bf16"
    assert numerics.resolve_precision("fp32") == "fp32"


def test_auto_trains_fp32_on_avx2_and_forced_bf16_warns(cpu_flags):
    cpu_flags("avx512f")  # AVX-512 without its bf16 extension still emulates bf16
    assert not numerics.native_bf16()
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert numerics.resolve_precision("auto") == "fp32"
        assert numerics.resolve_precision("fp32") == "fp32"
    with pytest.warns(RuntimeWarning, match="emulated"):
        assert numerics.resolve_precision("bf16") == "bf16"  # as asked, but slow


def test_no_cpuinfo_means_fp32(monkeypatch, tmp_path):
    monkeypatch.setattr(numerics, "CPUINFO", tmp_path / "missing")  # not Linux
    assert not numerics.native_bf16()
    assert numerics.resolve_precision("auto") == "fp32"
