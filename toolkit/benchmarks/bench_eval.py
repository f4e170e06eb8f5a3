"""Evaluation throughput: expert episodes/s over the held-out suite with 1 and 2 workers
(pool start-up included, as a user pays it), and the scaling ratio; and the shipped
policy's episodes/s on 2 workers, each acting on one torch thread (the default) against
each running torch and llvmpipe on every core (what the workers ran before), interleaved
repeat by repeat."""

from __future__ import annotations

import os
import shutil
import statistics
import tempfile
import time
from pathlib import Path

from toolkit.eval.runner import EvalConfig, evaluate
from toolkit.utils.backends import cores

SHIPPED = Path(__file__).resolve().parents[2] / "models" / "uav-cnn-gru-cylinders"
THREAD_VARS = ("OMP_NUM_THREADS", "LP_NUM_THREADS")


def _rate(cfg: EvalConfig, out: Path) -> float:
    t0 = time.perf_counter()
    result = evaluate(cfg, out, progress=False)
    return len(result["episodes"]) / (time.perf_counter() - t0)


def _thread_rows(quick: bool, tmp: Path) -> list[dict]:
    name = "eval/shared_vs_all_threads"
    if not (SHIPPED / "actor.safetensors").exists():
        return [{"name": name, "skipped": f"no policy at {SHIPPED}", "unit": "ratio"}]
    cfg = EvalConfig(
        policy=str(SHIPPED), suite="heldout", episodes=1 if quick else 3, workers=2, videos=False
    )
    saved = {k: os.environ.get(k) for k in THREAD_VARS}
    rates: dict[str, list[float]] = {"shared": [], "all": []}
    try:
        for rep in range(1 if quick else 3):
            for kind in rates:
                for k in THREAD_VARS:  # spawned workers inherit these
                    os.environ.pop(k, None)
                    if kind == "all":
                        os.environ[k] = str(cores())
                rates[kind].append(_rate(cfg, tmp / f"{kind}{rep}"))
    finally:
        for k, v in saved.items():
            os.environ.pop(k, None)
            if v is not None:
                os.environ[k] = v
    shared, every = (statistics.median(rates[k]) for k in ("shared", "all"))
    return [
        {"name": "eval/policy_episodes_shared_threads", "value": shared, "unit": "episodes/s"},
        {"name": "eval/policy_episodes_all_threads", "value": every, "unit": "episodes/s"},
        {"name": name, "value": shared / every, "unit": "ratio", "target": 1.0},
    ]


def run(quick: bool = False) -> list[dict]:
    episodes = 2 if quick else 6  # per row; the held-out suite has five rows
    tmp = Path(tempfile.mkdtemp(prefix="bench_eval_"))
    rates = {}
    try:
        for workers in (1, 2):
            cfg = EvalConfig(
                policy="expert", suite="heldout", episodes=episodes, workers=workers, videos=False
            )
            rates[workers] = _rate(cfg, tmp / f"w{workers}")
        threads = _thread_rows(quick, tmp)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return [
        {"name": "eval/episodes_1_worker", "value": rates[1], "unit": "episodes/s"},
        {"name": "eval/episodes_2_workers", "value": rates[2], "unit": "episodes/s"},
        {"name": "eval/2_vs_1_workers", "value": rates[2] / rates[1], "unit": "ratio"},
        *threads,
    ]


if __name__ == "__main__":
    for row in run():
        print(row)
