"""Where collection and evaluation tasks run: a local process pool (the default) or a Ray
cluster. Both sit behind `concurrent.futures`' `submit` / `wait`, so the drivers in
`toolkit.collect.collector` and `toolkit.eval.runner` are one loop for either backend."""

from __future__ import annotations

from concurrent.futures import Future, ProcessPoolExecutor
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


def make_executor(backend: str, workers: int, ray_address: str | None = None):
    """(executor, slots): what to submit to and how many tasks to keep in flight, or
    (None, 1) to run in this process."""
    if backend == "ray":
        ex = RayExecutor(ray_address)
        return ex, 2 * ex.cpus
    if workers > 1:
        return ProcessPoolExecutor(workers, mp_context=get_context("spawn")), 2 * workers
    return None, 1
