"""Evaluation throughput: expert episodes/s over the held-out suite with 1 and 2 workers
(pool start-up included, as a user pays it), and the scaling ratio."""

from __future__ import annotations

import shutil
import tempfile
import time
from pathlib import Path

from toolkit.eval.runner import EvalConfig, evaluate


def run(quick: bool = False) -> list[dict]:
    episodes = 2 if quick else 6  # per row; the held-out suite has five rows
    tmp = Path(tempfile.mkdtemp(prefix="bench_eval_"))
    rates = {}
    try:
        for workers in (1, 2):
            cfg = EvalConfig(
                policy="expert", suite="heldout", episodes=episodes, workers=workers, videos=False
            )
            t0 = time.perf_counter()
            result = evaluate(cfg, tmp / f"w{workers}", progress=False)
            rates[workers] = len(result["episodes"]) / (time.perf_counter() - t0)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return [
        {"name": "eval/episodes_1_worker", "value": rates[1], "unit": "episodes/s"},
        {"name": "eval/episodes_2_workers", "value": rates[2], "unit": "episodes/s"},
        {"name": "eval/2_vs_1_workers", "value": rates[2] / rates[1], "unit": "ratio"},
    ]


if __name__ == "__main__":
    for row in run():
        print(row)
