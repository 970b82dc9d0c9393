"""The Ray backend: one Ray actor (1 CPU) per worker, on the cluster at ``RAY_ADDRESS``.

Where this process has no Ray connection yet, the pool connects to ``RAY_ADDRESS`` or, with
none set, starts a local cluster of ``workers`` CPUs for its own life (no dashboard, a capped
object store); either way it disconnects when it closes.  Each actor starts with the driver's
values of the environment pins (``io.platform.PINNED_ENV``, through ``runtime_env``), builds one
:class:`~hypertasr.eval.runner.Worker`, and keeps it (policy and simulator) until the pool
closes.  Before any episode it compares its platform fingerprint (CPU class, package lock,
Python version, the pins' values) with the driver's: on any difference it refuses to run, and
the error names each differing item.

Ray is imported only inside this module's functions: the local backend never loads it.
"""

from __future__ import annotations

import contextlib
import logging
import os
import socket
from collections.abc import Iterator

from hypertasr.eval.runner import Factory, Job, JobResult, Worker, worker_setup
from hypertasr.io.platform import PlatformMismatch, check_fingerprint, fingerprint, pinned_env

log = logging.getLogger(__name__)

LOCAL_OBJECT_STORE_BYTES = 256 * 2**20
"""Object store of a local cluster this pool starts (results are a few MB at a time)."""
LOCAL_SYSTEM_CONFIG = {"worker_niceness": 0}
"""Ray runs its workers at niceness 15; on a local cluster they would lose the CPU to every other
process (and to local-backend workers), so they keep the driver's priority."""


def _ray():
    import ray

    return ray


def connect(num_cpus: int) -> bool:
    """Connect this process to ``RAY_ADDRESS``'s cluster, or start a local one of ``num_cpus``
    CPUs; False (and nothing done) where it is connected already.  True: the caller disconnects."""
    ray = _ray()
    if ray.is_initialized():
        return False
    quiet = {"logging_level": logging.WARNING, "include_dashboard": False}
    address = os.environ.get("RAY_ADDRESS")
    if address:
        ray.init(address=address, **quiet)
    else:
        ray.init(num_cpus=num_cpus, object_store_memory=LOCAL_OBJECT_STORE_BYTES,
                 _system_config=LOCAL_SYSTEM_CONFIG, **quiet)
    return True


@contextlib.contextmanager
def local_cluster(nodes: int, object_store_bytes: int = LOCAL_OBJECT_STORE_BYTES) -> Iterator[str]:
    """A cluster of ``nodes`` nodes x 1 CPU on this machine (``ray.cluster_utils``; no dashboard),
    with this process connected to it quietly (workers' output not shown); yields its address.
    For the tests and the benchmark: the same scheduling as a real cluster, on one host."""
    ray = _ray()
    from ray.cluster_utils import Cluster

    node = {"num_cpus": 1, "object_store_memory": object_store_bytes}
    cluster = Cluster(initialize_head=True, head_node_args={**node, "include_dashboard": False,
                                                            "_system_config": LOCAL_SYSTEM_CONFIG})
    try:
        for _ in range(nodes - 1):
            cluster.add_node(**node)
        ray.init(address=cluster.address, logging_level=logging.WARNING, log_to_driver=False)
        yield cluster.address
    finally:
        ray.shutdown()
        cluster.shutdown()


class _Actor:
    """One Ray worker; it runs nothing unless its platform is the driver's."""

    def __init__(self, factory: Factory, driver: dict[str, str]):
        node = _ray().get_runtime_context().get_node_id()
        self.place = f"Ray worker pid {os.getpid()} on {socket.gethostname()} node {node[:12]}"
        try:
            check_fingerprint(driver, self.place)
            self._refusal: PlatformMismatch | None = None
        except PlatformMismatch as exc:
            self._refusal = exc
        worker_setup()
        self._worker = Worker(factory)

    def ready(self) -> str:
        """Where this worker runs; raises :class:`PlatformMismatch` if it refuses to."""
        if self._refusal is not None:
            raise self._refusal
        return self.place

    def run(self, job: Job) -> JobResult:
        self.ready()
        return self._worker.run(job)


class RayWorkers:
    """``workers`` actors (at most the cluster's CPUs) that live until :meth:`close`.

    ``driver``: the fingerprint the workers must have (default: this process's)."""

    def __init__(self, factory: Factory, workers: int, driver: dict[str, str] | None = None):
        ray = _ray()
        self._own = connect(workers)
        self._actors: list = []
        self._running: dict = {}
        try:
            cpus = int(ray.cluster_resources().get("CPU", 0))
            if cpus < 1:
                raise RuntimeError("the Ray cluster has no CPUs")
            if cpus < workers:
                log.warning("eval.workers=%d, but the Ray cluster has %d CPUs: %d workers", workers, cpus, cpus)
            actor = ray.remote(num_cpus=1, max_restarts=0)(_Actor).options(runtime_env={"env_vars": pinned_env()})
            expected = driver or fingerprint()
            self._actors = [actor.remote(factory, expected) for _ in range(min(workers, cpus))]
            self.places = self._get([a.ready.remote() for a in self._actors])
        except BaseException:
            self.close()
            raise
        self.size = len(self._actors)

    def submit(self, worker: int, index: int, job: Job) -> None:
        self._running[self._actors[worker].run.remote(job)] = (worker, index)

    def wait(self) -> tuple[int, int, JobResult]:
        (ref,), _ = _ray().wait(list(self._running), num_returns=1)
        worker, index = self._running.pop(ref)
        return worker, index, self._get(ref)

    @staticmethod
    def _get(refs):
        """``ray.get``; a worker's refusal comes out as the :class:`PlatformMismatch` it raised."""
        ray = _ray()
        try:
            return ray.get(refs)
        except ray.exceptions.RayTaskError as exc:
            if isinstance(exc.cause, PlatformMismatch):
                raise PlatformMismatch(str(exc.cause)) from None
            raise

    def close(self) -> None:
        ray = _ray()
        for a in self._actors:
            ray.kill(a)
        self._actors, self._running = [], {}
        if self._own:
            ray.shutdown()
            self._own = False
