"""Where the work runs: in this process, one job after another, or as Ray tasks (`--ray`).

Ray is optional (the `uavcover[cluster]` extra) and imported only here, inside the
functions that use it, so that the core install and `uavcover --help` never load it.
`executor(address, workers)` gives an `Executor`; `Executor.run(fn, jobs, cpus)` runs
`fn(job)` for every job and yields `(index, result)` as each finishes, in whatever order
they finish. The callers (`uavcover eval`, `reproduce`, `sweep`) write each result as it
comes, so an interrupted run keeps what had finished.

A job's files come back as bytes (`pack` / `unpack`), never as a path: on a `ray://`
cluster the driver shares no filesystem with the workers, and the checkpoints are small
(about 0.1-1 MB). The jobs' inputs go the same way (a policy checkpoint travels as its
bytes), so a worker needs uavcover installed and nothing else from the driver's disk.
"""

from __future__ import annotations

import os
import tempfile
import time
import uuid
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, Protocol

from uavcover import __version__
from uavcover.errors import InputError

if TYPE_CHECKING:
    from uavcover.env.config import TaskConfig
    from uavcover.planners.evaluate import EvalResult

#: What a command given --ray without Ray tells the user to install.
RAY_INSTALL = "pip install 'uavcover[cluster]'"


class Executor(Protocol):
    """Runs jobs; `workers` is how many CPUs' worth of them run at once."""

    workers: int

    def run(
        self, fn: Callable[[Any], Any], jobs: Sequence[Any], cpus: int | Sequence[int] = 1
    ) -> Iterator[tuple[int, Any]]:
        """`fn(job)` for every job; yields (index into jobs, result) as each finishes.
        `cpus`: what one job uses (the Ray resource it reserves), or one figure per job."""


class LocalExecutor:
    """Every job in this process, in order (what a command does without --ray)."""

    workers = 1

    def run(
        self, fn: Callable[[Any], Any], jobs: Sequence[Any], cpus: int | Sequence[int] = 1
    ) -> Iterator[tuple[int, Any]]:
        """`fn(job)` for each job in turn (`cpus` is not enforced: a job pins itself)."""
        for i, job in enumerate(jobs):
            yield i, fn(job)


class RayExecutor:
    """Each job a Ray task reserving its CPUs; at most `workers` CPUs' worth in flight."""

    def __init__(self, ray: Any, workers: int) -> None:
        self.ray = ray
        self.workers = max(1, workers)

    def run(
        self, fn: Callable[[Any], Any], jobs: Sequence[Any], cpus: int | Sequence[int] = 1
    ) -> Iterator[tuple[int, Any]]:
        """Submit in order, yield as they finish; pending tasks are cancelled on exit
        (an error, Ctrl-C, or the caller stopping early)."""
        ray = self.ray
        need = [cpus] * len(jobs) if isinstance(cpus, int) else list(cpus)
        # a job asking for more CPUs than may be used at all would wait forever
        need = [max(1, min(c, self.workers)) for c in need]
        # max_retries=0: a job that fails is a result to report, not to run twice
        task = ray.remote(max_retries=0)(fn)
        pending: dict[Any, int] = {}
        queue = list(range(len(jobs)))
        try:
            while queue or pending:
                # the next job starts while its CPUs fit in `workers` (or nothing runs)
                while queue and (
                    not pending
                    or sum(need[j] for j in pending.values()) + need[queue[0]] <= self.workers
                ):
                    i = queue.pop(0)
                    pending[task.options(num_cpus=need[i]).remote(jobs[i])] = i
                done, _ = ray.wait(list(pending), num_returns=1)
                i = pending.pop(done[0])
                yield i, _result(ray, done[0])
        finally:
            for ref in pending:
                # not force=True: force-killed workers, then ray.shutdown(), aborted Ray
                # 2.61 on Ctrl-C (a failed check in its task manager)
                ray.cancel(ref)


def _result(ray: Any, ref: Any) -> Any:
    """A finished task's value; a bad-input error it raised comes back as itself, so the
    command prints its one line (Ray wraps it with the worker's traceback)."""
    try:
        return ray.get(ref)
    except ray.exceptions.RayTaskError as err:
        if isinstance(err.cause, InputError):
            raise err.cause from None
        raise


def import_ray() -> Any:
    """The `ray` module; InputError (one line, exit 2) naming the extra if it is missing."""
    try:
        import ray
    except ImportError:
        raise InputError(f"--ray needs Ray, which is not installed: {RAY_INSTALL}") from None
    return ray


def check_address(address: str) -> str:
    """`local`, `auto` or `ray://HOST:PORT`, else InputError."""
    if address in ("local", "auto"):
        return address
    if address.startswith("ray://"):
        host, sep, port = address.removeprefix("ray://").rpartition(":")
        if host and sep and port.isdigit():
            return address
    raise InputError(
        f"--ray {address!r}: use local (a Ray runtime on this machine), auto (the cluster "
        "`ray start` made) or ray://HOST:PORT (a remote cluster's client port, often 10001)"
    )


@contextmanager
def executor(address: str | None, workers: int | None = None) -> Iterator[Executor]:
    """The executor for `--ray ADDRESS` (None: this process) and `--workers N`.

    local: starts a Ray runtime here with N CPUs (default: all of them) and stops it after.
    auto / ray://HOST:PORT: joins that cluster; N caps the CPUs in use (default: all the
    cluster has). A process already connected to Ray (a test's runtime) keeps its own.
    """
    if workers is not None and workers < 1:
        raise InputError(f"--workers must be at least 1, got {workers}")
    if address is None:
        if workers not in (None, 1):
            raise InputError("--workers needs --ray (without it the work runs in this process)")
        yield LocalExecutor()
        return
    address = check_address(address)
    ray = import_ray()
    owned = not ray.is_initialized()
    if owned:
        _init(ray, address, workers)
    try:
        if address != "local":
            _check_workers(ray)
        cluster_cpus = int(ray.cluster_resources().get("CPU", 1))
        yield RayExecutor(ray, min(workers or cluster_cpus, cluster_cpus))
    finally:
        if owned:
            ray.shutdown()


def _init(ray: Any, address: str, workers: int | None) -> None:
    # Worker output stays in the session's logs (/tmp/ray/session_latest/logs): the driver
    # shows its own progress, and a failing job comes back as the exception it raised.
    settings: dict[str, Any] = {"log_to_driver": False}
    if address == "local":
        settings |= {"num_cpus": workers or os.cpu_count() or 1, "include_dashboard": False}
    try:
        ray.init(address=address, **settings)
    except ConnectionError as err:
        raise InputError(f"--ray {address}: cannot connect ({err})") from None


def _worker_version() -> str:
    return __version__


def _check_workers(ray: Any) -> None:
    """A worker must run the driver's uavcover: jobs travel as references to its code."""
    try:
        theirs = ray.get(ray.remote(_worker_version).options(num_cpus=0).remote(), timeout=120)
    except Exception as err:  # a worker without uavcover fails to unpickle the function
        raise InputError(
            f"--ray: the cluster's workers cannot run uavcover ({type(err).__name__}); "
            f"install uavcover[cluster] {__version__} on every node"
        ) from None
    if theirs != __version__:
        raise InputError(
            f"--ray: the workers run uavcover {theirs}, this driver {__version__}; "
            "install the same version on every node"
        )


# -- files as bytes ---------------------------------------------------------------------------
def pack(folder: Path) -> dict[str, bytes]:
    """The files directly in `folder`, name -> bytes (what a job sends back)."""
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir()) if p.is_file()}


def unpack(files: dict[str, bytes], folder: Path) -> None:
    """Write `files` (from `pack`) into `folder`, each atomically."""
    folder.mkdir(parents=True, exist_ok=True)
    for name, data in files.items():
        write_atomic(folder / name, data)


def write_atomic(path: Path, data: bytes | str) -> None:
    """Write `path` whole or not at all: a temporary sibling, then a rename."""
    raw = data.encode() if isinstance(data, str) else data
    # open() rather than mkstemp: the file gets the umask's mode, as any other output
    tmp = path.with_name(f".{path.name}.{os.getpid()}.{uuid.uuid4().hex[:8]}.tmp")
    try:
        with open(tmp, "xb") as f:
            f.write(raw)
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


@contextmanager
def policy_file(name: str, data: bytes) -> Iterator[Path]:
    """A checkpoint sent as bytes, as a file the planners can load (`name` keeps its
    suffix, .pt or .npz, which says how to read it)."""
    with tempfile.TemporaryDirectory(prefix="uavcover-policy-") as tmp:
        path = Path(tmp) / name
        path.write_bytes(data)
        yield path


@contextmanager
def pinned(cpus: int = 1) -> Iterator[None]:
    """torch and numba use `cpus` threads inside the block (a sweep trial's one CPU)."""
    import numba
    import torch

    before = torch.get_num_threads(), numba.get_num_threads()
    torch.set_num_threads(cpus)
    numba.set_num_threads(min(cpus, numba.config.NUMBA_NUM_THREADS))
    try:
        yield
    finally:
        torch.set_num_threads(before[0])
        numba.set_num_threads(before[1])


# -- evaluation in chunks ---------------------------------------------------------------------
def evaluate_on(
    ex: Executor,
    planner: str,
    config: TaskConfig,
    trials: int,
    seed: int,
    options: dict[str, Any] | None = None,
    note: Callable[[str], None] | None = None,
) -> EvalResult:
    """`planners.evaluate.evaluate` with the trials split into one chunk per worker.

    Chunks are consecutive seed ranges, merged in seed order, so the result is the one
    batch's (`evaluate.merge`). A planner whose trials depend on their batch
    (`independent_trials`) runs as one chunk, and `note` says so.
    """
    from uavcover.planners.evaluate import evaluate, independent_trials, merge

    options = dict(options or {})
    if trials < 1 or seed < 0:  # the harness's own messages
        return evaluate(planner, config, trials, seed, options)
    chunks = ex.workers
    if chunks > 1 and not independent_trials(planner, options):
        chunks = 1
        if note:
            note(
                f"{planner} breaks ties with one random generator for the whole batch, so its "
                "trials run as one chunk (split, they would differ from a local run)"
            )
    policy = _policy_payload(options.pop("policy", None))
    sizes = [trials // chunks + (1 if i < trials % chunks else 0) for i in range(chunks)]
    starts = [seed + sum(sizes[:i]) for i in range(chunks)]
    jobs = [
        _EvalChunk(planner, config, n, s, options, policy)
        for n, s in zip(sizes, starts, strict=True)
        if n > 0
    ]
    t0 = time.perf_counter()
    parts = dict(ex.run(_evaluate_chunk, jobs))
    return merge([parts[i] for i in range(len(jobs))], wall_s=time.perf_counter() - t0)


@dataclass(frozen=True)
class _EvalChunk:
    planner: str
    config: TaskConfig
    trials: int
    seed: int
    options: dict[str, Any]
    policy: tuple[str, bytes] | str | None  # a file's (name, bytes), a builtin: spec, or none


def _policy_payload(spec: str | None) -> tuple[str, bytes] | str | None:
    """A policy as a worker can load it: builtin specs as they are, a file as its bytes."""
    if spec is None or spec == "builtin" or spec.startswith("builtin:"):
        return spec
    path = Path(spec)
    try:
        return path.name, path.read_bytes()
    except OSError as err:
        raise InputError(f"--policy {spec}: cannot read it ({err.strerror})") from None


def _evaluate_chunk(job: _EvalChunk) -> EvalResult:
    import uavcover.learn  # noqa: F401  (registers the learned planners in the worker)
    from uavcover.planners.evaluate import evaluate

    if not isinstance(job.policy, tuple):
        options = job.options | ({"policy": job.policy} if job.policy else {})
        return evaluate(job.planner, job.config, job.trials, job.seed, options)
    name, data = job.policy
    with policy_file(name, data) as path:
        options = job.options | {"policy": str(path)}
        return evaluate(job.planner, job.config, job.trials, job.seed, options)
