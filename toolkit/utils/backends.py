"""Where collection and evaluation tasks run: a local process pool (the default) or a Ray
cluster. Both sit behind `concurrent.futures`' `submit` / `wait`, so the drivers in
`toolkit.collect.collector` and `toolkit.eval.runner` are one loop for either backend."""

from __future__ import annotations

import os
from concurrent.futures import Future, ProcessPoolExecutor
from contextlib import contextmanager
from multiprocessing import get_context

from toolkit.utils.errors import ConfigError

BACKENDS = ("local", "ray")
DEFAULT_BACKEND = "local"
RAY_HINT = "--backend ray needs the optional extra: pip install 'uav-toolkit[ray]'"


class BackendError(ConfigError):
    """A backend that cannot start (reported by the CLI in one line, exit status 2)."""


def check_backend(backend: str, ray_address: str | None) -> None:
    if backend not in BACKENDS:
        raise ConfigError(f"--backend must be one of {', '.join(BACKENDS)}, got {backend!r}")
    if ray_address is not None and backend != "ray":
        raise ConfigError("--ray-address needs --backend ray")


def _import_ray():
    try:
        import ray
    except ImportError:
        raise BackendError(RAY_HINT) from None
    return ray


class RayExecutor:
    """Ray tasks behind `submit`. Without an address it starts a local Ray instance (and
    stops it on shutdown); with one it joins that cluster. A task whose worker dies is
    retried `max_retries` times; tasks must therefore be idempotent, as collection blocks
    (written to a temporary folder, then renamed) and evaluation episodes are."""

    def __init__(self, address: str | None = None, max_retries: int = 3) -> None:
        self.ray = ray = _import_ray()
        self.owns_ray = not ray.is_initialized()
        if self.owns_ray:
            try:
                ray.init(address=address, include_dashboard=False, log_to_driver=False)
            except (ConnectionError, ValueError, RuntimeError) as e:
                raise BackendError(f"cannot reach the Ray cluster at {address}: {e}") from None
        self.max_retries = max_retries
        self._remotes: dict = {}

    @property
    def cpus(self) -> int:
        return max(1, int(self.ray.cluster_resources().get("CPU", 1)))

    def submit(self, fn, *args) -> Future:
        remote = self._remotes.get(fn)
        if remote is None:
            remote = self._remotes[fn] = self.ray.remote(num_cpus=1, max_retries=self.max_retries)(
                fn
            )
        return remote.remote(*args).future()

    def shutdown(self, wait: bool = True, cancel_futures: bool = False) -> None:
        if self.owns_ray:
            self.ray.shutdown()


def cores() -> int:
    """The cores this process may run on."""
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1


def _act_on_one_thread() -> int | None:
    """Torch on one intra-op thread unless the user set OMP_NUM_THREADS; the count before."""
    if "OMP_NUM_THREADS" in os.environ:
        return None
    import torch

    before = torch.get_num_threads()
    torch.set_num_threads(1)
    return before


def rollout_worker(render_threads: int) -> None:
    """A pool worker's initializer. Rollouts act on one torch thread: the policy's
    per-step forward passes are too small to split, and with torch's default (every
    core) in each of K workers they waited on each other (evaluation on 2 cores ran
    1.7-2.0x as fast so, `eval/shared_vs_all_threads`). One thread everywhere also keeps the
    numbers the same whatever the worker count: the thread count changes the rounding, so
    flights diverge. Mesa llvmpipe gets the worker's share of the cores."""
    os.environ.setdefault("LP_NUM_THREADS", str(render_threads))  # read when GL starts
    _act_on_one_thread()


@contextmanager
def rollouts_in_process():
    """Rollouts in this process (`--workers 1`) act on one torch thread, as pool workers
    do; training threads are restored afterwards."""
    before = _act_on_one_thread()
    try:
        yield
    finally:
        if before is not None:
            import torch

            torch.set_num_threads(before)


def make_executor(backend: str, workers: int, ray_address: str | None = None):
    """(executor, slots): what to submit to and how many tasks to keep in flight, or
    (None, 1) to run in this process (then use `rollouts_in_process`). Ray runs each
    task with OMP_NUM_THREADS=1 itself (num_cpus=1)."""
    if backend == "ray":
        ex = RayExecutor(ray_address)
        return ex, 2 * ex.cpus
    if workers > 1:
        pool = ProcessPoolExecutor(
            workers,
            mp_context=get_context("spawn"),
            initializer=rollout_worker,
            initargs=(max(1, cores() // workers),),
        )
        return pool, 2 * workers
    return None, 1
