"""Dataset read path: decode rate, sampler against lerobot's own stacked reads, disk use;
and merging many collections, each source's files kept against lerobot's packing."""

from __future__ import annotations

import shutil
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np

from toolkit.collect.collector import CollectConfig, collect
from toolkit.datasets.memory import FrameStore, TransitionSampler
from toolkit.datasets.schema import IMAGE_KEY, STATE_KEY
from toolkit.datasets.writer import aggregate, open_lerobot


def run(quick: bool = False) -> list[dict]:
    tmp = Path(tempfile.mkdtemp(prefix="bench_data_"))
    try:
        root = tmp / "ds"
        collect(
            CollectConfig(episodes=4 if quick else 12, family="spheres", block_size=4),
            root,
            progress=False,
        )
        decode = []
        for _ in range(3):
            t0 = time.perf_counter()
            store = FrameStore.load(root)
            decode.append(len(store) / (time.perf_counter() - t0))

        sampler = TransitionSampler(store, seed=0)
        batch, rates = 256, []
        for _ in range(5):
            t0, n = time.perf_counter(), 0
            while time.perf_counter() - t0 < (0.2 if quick else 0.5):
                sampler.sample(batch)
                n += batch
            rates.append(n / (time.perf_counter() - t0))

        stacked = [-0.3, -0.2, -0.1, 0.0]
        ds = open_lerobot(root, delta_timestamps={IMAGE_KEY: stacked, STATE_KEY: [0.0]})
        idx = np.random.default_rng(0).integers(0, len(ds), 30 if quick else 100)
        ds[int(idx[0])]
        t0 = time.perf_counter()
        for i in idx:
            ds[int(i)]
        lerobot_rate = len(idx) / (time.perf_counter() - t0)
        disk = sum(
            p.stat().st_size for p in root.rglob("*") if p.is_file() and ".shards" not in p.parts
        )
        frames = len(store)
        merge = {pack: _merge_seconds(root, 4 if quick else 16, pack) for pack in (True, False)}
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    sample_rate = statistics.median(rates)
    return [
        {"name": "data/decode", "value": statistics.median(decode), "unit": "frames/s"},
        {"name": "data/sampler_b256", "value": sample_rate, "unit": "samples/s"},
        {"name": "data/lerobot_getitem_stacked", "value": lerobot_rate, "unit": "items/s"},
        {
            "name": "data/sampler_vs_lerobot",
            "value": sample_rate / lerobot_rate,
            "unit": "ratio",
            "target": 100.0,
        },
        {"name": "data/bytes_per_frame", "value": disk / frames, "unit": "bytes"},
        {
            "name": "data/merge_kept_vs_packed",
            "value": merge[True] / merge[False],
            "unit": "ratio",
            "target": 2.0,
        },
    ]


def _merge_seconds(root: Path, copies: int, pack: bool) -> float:
    """Wall time to merge `copies` of `root` into one dataset."""
    out = root.parent / f"merged-{pack}"
    t0 = time.perf_counter()
    aggregate([root] * copies, out, pack=pack)
    seconds = time.perf_counter() - t0
    shutil.rmtree(out)
    return seconds


if __name__ == "__main__":
    for row in run():
        print(row)
