"""The command line that the probes share (its own module: `results` is imported by
`study`, so it cannot import `study` back)."""

from __future__ import annotations

import argparse
import os
from pathlib import Path

from experiments.study import ROOT, SCALES


def probe_main(
    doc: str,
    run,
    write,
    out: Path,
    seeds: tuple[int, ...] | None = None,
    scale: str = "full",
) -> None:
    """The command line that the probes share: `run(out, scale, workers[, seeds])`, then
    `write(out, docs, scale)`, at `--scale` (default `scale`). A probe that takes `seeds`
    also gets `--seeds`."""
    p = argparse.ArgumentParser(description=doc.splitlines()[0])
    p.add_argument("--scale", choices=tuple(SCALES), default=scale)
    p.add_argument("--out", type=Path, default=out)
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--docs", type=Path, default=ROOT / "docs")
    if seeds is not None:
        p.add_argument("--seeds", type=int, nargs="+", default=list(seeds))
    args = p.parse_args()
    os.environ.setdefault("MUJOCO_GL", "egl")
    os.environ.setdefault("HF_HUB_OFFLINE", "1")
    scale = SCALES[args.scale]
    if seeds is None:
        run(args.out, scale, args.workers)
    else:
        run(args.out, scale, args.workers, tuple(args.seeds))
    print(f"wrote {write(args.out, args.docs, scale)}")
