"""Per-suite metrics with confidence intervals; aggregate IQM across runs via rliable."""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence

import numpy as np


def wilson_interval(successes: int, n: int, z: float = 1.959963984540054) -> tuple[float, float]:
    """Wilson score interval for a binomial proportion (95% by default)."""
    if n <= 0:
        return (0.0, 1.0)
    p = successes / n
    denom = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denom
    return (max(0.0, centre - half), min(1.0, centre + half))


def spl(
    success: Sequence[bool], path_length: Sequence[float], expert_length: Sequence[float]
) -> float:
    """Success weighted by (expert) path length: mean of S * l / max(p, l)."""
    terms = [
        (ref / max(flown, ref) if ok and ref > 0 else 0.0)
        for ok, flown, ref in zip(success, path_length, expert_length, strict=True)
    ]
    return float(np.mean(terms)) if terms else 0.0


def left_bounds(episode: dict) -> bool:
    """A crash out of the flight volume, not into an obstacle. Results written before eval
    recorded it tell it by the clearance: any obstacle contact ends a flight at a clearance
    <= 0, so a crash whose clearance stayed positive left the bounds."""
    if "out_of_bounds" in episode:
        return bool(episode["out_of_bounds"])
    return bool(episode["collision"]) and episode.get("min_clearance", 0.0) > 0


def summarize(rows: Sequence[dict]) -> dict:
    n = len(rows)
    k = sum(r["success"] for r in rows)
    lo, hi = wilson_interval(k, n)
    return {
        "episodes": n,
        "success_rate": k / n if n else 0.0,
        "success_ci": [lo, hi],
        "collision_rate": float(np.mean([r["collision"] for r in rows])) if n else 0.0,
        "out_of_bounds_rate": float(np.mean([left_bounds(r) for r in rows])) if n else 0.0,
        "timeout_rate": float(np.mean([r["timeout"] for r in rows])) if n else 0.0,
        "spl": spl(
            [r["success"] for r in rows],
            [r["path_length"] for r in rows],
            [r["expert_path_length"] for r in rows],
        ),
        "mean_min_clearance": float(np.mean([r["min_clearance"] for r in rows])) if n else 0.0,
        "mean_return": float(np.mean([r["return"] for r in rows])) if n else 0.0,
        **(
            {"label_mse": float(np.mean([r["label_mse"] for r in rows]))}
            if n and "label_mse" in rows[0]
            else {}
        ),
    }


def iqm_with_ci(
    scores: np.ndarray, reps: int = 2000, seed: int = 0
) -> tuple[float, tuple[float, float]]:
    """Interquartile mean over runs x tasks with a stratified bootstrap CI (rliable)."""
    from rliable import library as rly
    from rliable import metrics

    scores = np.atleast_2d(np.asarray(scores, dtype=float))
    # rliable's StratifiedBootstrap draws its resamples from numpy's global RNG, whatever
    # random_state says: seed it for the call and put the caller's state back.
    outer = np.random.get_state()  # noqa: NPY002
    np.random.seed(seed)  # noqa: NPY002
    try:
        with warnings.catch_warnings():  # arch's notice about rliable's random_state argument
            warnings.simplefilter("ignore", FutureWarning)
            est, cis = rly.get_interval_estimates(
                {"x": scores},
                lambda x: np.array([metrics.aggregate_iqm(x)]),
                reps=reps,
                random_state=np.random.RandomState(seed),
            )
    finally:
        np.random.set_state(outer)  # noqa: NPY002
    return float(est["x"][0]), (float(cis["x"][0, 0]), float(cis["x"][1, 0]))
