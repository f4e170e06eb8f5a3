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


# (axis, low 0 / high 1) -> the name of a bound of the flight volume; flights run along x.
FACES = {
    (0, 0): "start end",
    (0, 1): "far end",
    (1, 0): "sides",
    (1, 1): "sides",
    (2, 0): "floor",
    (2, 1): "ceiling",
}
# How a flight can fail, in the order tables list them: into an obstacle (the ground
# included), out through one of the bounds, or out of time.
FAILURES = ("obstacle", "ceiling", "floor", "sides", "start end", "far end", "timeout")


def exit_face(
    position: Sequence[float], bounds_min: Sequence[float], bounds_max: Sequence[float]
) -> str:
    """The bound a flight that ended at `position` left through: the one it is furthest
    beyond, or the nearest one when it is still inside (records that stopped short)."""
    p = np.asarray(position, float)
    gaps = np.stack([p - np.asarray(bounds_min, float), np.asarray(bounds_max, float) - p], 1)
    axis, side = np.unravel_index(np.argmin(gaps), gaps.shape)
    return FACES[int(axis), int(side)]


def failure(
    episode: dict, end: Sequence[float], bounds_min: Sequence[float], bounds_max: Sequence[float]
) -> str | None:
    """How an episode record failed, one of FAILURES (None for a success). `end` is its last
    position; the bounds are its scene's."""
    if episode["success"]:
        return None
    if not episode["collision"]:
        return "timeout"
    if not left_bounds(episode):
        return "obstacle"
    return exit_face(end, bounds_min, bounds_max)


def failure_counts(rows: Sequence[dict]) -> dict[str, int]:
    """FAILURES -> how many of the records failed that way (kinds with none left out)."""
    kinds = [r["failure"] for r in rows]
    return {k: kinds.count(k) for k in FAILURES if k in kinds}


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
        **({"failures": failure_counts(rows)} if n and "failure" in rows[0] else {}),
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
