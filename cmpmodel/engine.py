"""Execution engines: where the many model evaluations of a sweep or a sensitivity analysis run.

Every batch of evaluations goes through one seam, :class:`Engine`: a function
applied to a list of chunks, with results returned in chunk order. The
default :class:`LocalEngine` runs the chunks on a thread pool, one thread per
core: the numba kernels release the GIL (``nogil=True``), so the batched
torque kernels of two chunks run on two cores at once. A distributed engine
(:class:`cmpmodel.dask_engine.DaskEngine`) implements the same one method;
:class:`ProcessEngine` runs chunks in worker processes of this machine.

Contract of ``map_chunks(fn, chunks, progress=None)``:

- ``fn(chunk)`` is called once per chunk and must be pure (no shared state),
  so the result does not depend on which worker ran which chunk;
- the result is ``[fn(c) for c in chunks]``, in that order, whatever the
  order of completion;
- ``progress(done, total)``, if given, is called in the caller's thread after
  each chunk completes, with the number of chunks done so far;
- an exception raised by ``fn`` propagates to the caller (the first chunk's
  exception in chunk order; a distributed engine may stop at the first one
  that arrives).

An engine may also carry ``chunk_seconds``, the least work one chunk should
hold [s]: :func:`plan` sizes chunks from it and a per-item cost estimate, so
that a chunk outweighs the engine's per-chunk overhead; and ``inline_seconds``,
the estimated work below which all of it is one chunk. A run that is
cancelled raises :class:`Cancelled`.
"""

from __future__ import annotations

import math
import multiprocessing
import os
import threading
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor, ThreadPoolExecutor, as_completed
from typing import Any, Protocol, TypeVar, runtime_checkable

from .errors import ParameterError

T = TypeVar("T")
R = TypeVar("R")

#: Progress callback: ``progress(done, total)`` in units of chunks.
Progress = Callable[[int, int], None]


class Cancelled(RuntimeError):
    """A batch of evaluations was cancelled before it completed (no partial result is returned)."""


@runtime_checkable
class Engine(Protocol):
    """What runs a batch of evaluations (see the module docstring for the contract)."""

    #: number of chunks the engine can run at once (used to choose chunk sizes)
    workers: int

    def map_chunks(self, fn: Callable[[Any], R], chunks: Sequence[Any],
                   progress: Progress | None = None) -> list[R]:
        """``[fn(c) for c in chunks]``, evaluated by the engine's workers, in chunk order."""
        ...


def split(items: Sequence[T], workers: int, chunk_size: int | None = None,
          min_chunk: int = 64) -> list[Sequence[T]]:
    """Consecutive chunks of ``items``: at least ``min_chunk`` items each, about 4 per worker.

    Four chunks per worker balance uneven costs (a chunk of slow points) while
    keeping the per-chunk overhead small; ``chunk_size`` overrides the choice.

    Parameters
    ----------
    items : sequence
        What to split, in order.
    workers : int
        Number of workers that will run the chunks.
    chunk_size : int, optional
        Items per chunk (default: about four chunks per worker).
    min_chunk : int, optional
        Fewest items in a chunk.
    """
    n = len(items)
    if n == 0:
        return []
    if chunk_size is None:
        chunk_size = max(min_chunk, -(-n // (4 * max(workers, 1))))
    chunk_size = max(int(chunk_size), 1)
    return [items[i:i + chunk_size] for i in range(0, n, chunk_size)]


def plan(items: Sequence[T], engine: Engine, cost: float | None = None) -> list[Sequence[T]]:
    """Chunks of ``items`` for ``engine``: each worth at least ``engine.chunk_seconds`` of work.

    Parameters
    ----------
    items : sequence
        The work items, in order.
    engine : Engine
        Its ``workers`` sets about four chunks per worker; its ``chunk_seconds``
        (if any) [s] the least work per chunk.
    cost : float, optional
        Estimated cost of one item [s] (e.g. the sum of the outputs' cost hints).
        Without it, or for an engine without ``chunk_seconds``, the chunks are
        those of :func:`split` (at least 64 items).

    Returns
    -------
    list of sequences
        Consecutive chunks covering ``items`` in order.
    """
    seconds = getattr(engine, "chunk_seconds", None)
    if cost is None or not seconds or not cost > 0 or not math.isfinite(cost):
        return split(items, engine.workers)
    if cost * len(items) <= getattr(engine, "inline_seconds", 0.0):
        return [items]
    return split(items, engine.workers, min_chunk=max(1, math.ceil(seconds / cost)))


class LocalEngine:
    """Thread-pool engine on this machine (the default).

    Parameters
    ----------
    workers : int, optional
        Number of threads; default the number of cores available to the process.
        With 1 the chunks run in the calling thread.
    chunk_seconds : float
        Least work per chunk [s] when the cost of an item is known (see :func:`plan`);
        a hand-off to the pool costs some tens of microseconds.
    inline_seconds : float
        Work estimated at no more than this [s] runs in the calling thread as one
        chunk: threads share the GIL, so they speed up only the GIL-free kernels, and
        on a job this small the hand-offs and the switching of the GIL cost more than
        they save (the 25 runs of the roller-ripple tornado, estimated at 12.5 ms:
        3.5 ms in the calling thread, 6.8 ms on two threads).
    """

    def __init__(self, workers: int | None = None, chunk_seconds: float = 5e-4, inline_seconds: float = 0.02):
        self.workers = _check_workers(workers)
        self.chunk_seconds = float(chunk_seconds)
        self.inline_seconds = float(inline_seconds)
        self._pool: ThreadPoolExecutor | None = None
        self._lock = threading.Lock()

    def _executor(self) -> ThreadPoolExecutor:
        with self._lock:
            if self._pool is None:
                self._pool = ThreadPoolExecutor(self.workers, thread_name_prefix="cmpmodel")
            return self._pool

    def map_chunks(self, fn: Callable[[Any], R], chunks: Sequence[Any],
                   progress: Progress | None = None) -> list[R]:
        """``[fn(c) for c in chunks]`` on the thread pool, in chunk order."""
        total = len(chunks)
        if self.workers == 1 or total <= 1 or threading.current_thread().name.startswith("cmpmodel"):
            # inline: one worker, one chunk, or a nested call from a worker (no pool deadlock)
            out = []
            for i, c in enumerate(chunks):
                out.append(fn(c))
                if progress is not None:
                    progress(i + 1, total)
            return out
        pool = self._executor()
        futures = {pool.submit(fn, c): i for i, c in enumerate(chunks)}
        results: list[Any] = [None] * total
        errors: dict[int, BaseException] = {}
        done = 0
        for fut in as_completed(futures):
            i = futures[fut]
            exc = fut.exception()
            if exc is None:
                results[i] = fut.result()
            else:
                errors[i] = exc
            done += 1
            if progress is not None:
                progress(done, total)
        if errors:
            raise errors[min(errors)]
        return results

    def close(self) -> None:
        """Shut the thread pool down (it is started again on the next call)."""
        with self._lock:
            if self._pool is not None:
                self._pool.shutdown(wait=True)
                self._pool = None

    def __repr__(self) -> str:
        return f"LocalEngine(workers={self.workers})"


def _check_workers(workers) -> int:
    if workers is None:
        workers = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    if isinstance(workers, bool) or int(workers) != workers or int(workers) < 1:
        raise ParameterError("workers", f"got {workers!r}; allowed: an integer >= 1", value=workers,
                             allowed="an integer >= 1")
    return int(workers)


class ProcessEngine:
    """Engine of worker processes on this machine, for work that holds the GIL (e.g. CSV parsing).

    ``fn`` and the chunks must be picklable (module-level functions,
    ``functools.partial`` of them, registry outputs). The processes are
    started with ``spawn`` on first use and kept until :meth:`close`.

    Parameters
    ----------
    workers : int, optional
        Number of processes; default the number of cores available.
    chunk_seconds : float
        Least work per chunk [s] (see :func:`plan`): a hand-off pickles the chunk
        and its result through a pipe.
    """

    def __init__(self, workers: int | None = None, chunk_seconds: float = 0.02):
        self.workers = _check_workers(workers)
        self.chunk_seconds = float(chunk_seconds)
        self._pool: ProcessPoolExecutor | None = None
        self._lock = threading.Lock()

    def map_chunks(self, fn: Callable[[Any], R], chunks: Sequence[Any],
                   progress: Progress | None = None) -> list[R]:
        """``[fn(c) for c in chunks]`` in the worker processes, in chunk order."""
        with self._lock:
            if self._pool is None:
                self._pool = ProcessPoolExecutor(self.workers,
                                                 mp_context=multiprocessing.get_context("spawn"))
            pool = self._pool
        futures = {pool.submit(fn, c): i for i, c in enumerate(chunks)}
        results: list[Any] = [None] * len(chunks)
        try:
            for done, fut in enumerate(as_completed(futures), 1):
                results[futures[fut]] = fut.result()
                if progress is not None:
                    progress(done, len(chunks))
        except BaseException:
            for fut in futures:
                fut.cancel()
            raise
        return results

    def close(self) -> None:
        """Stop the worker processes (they are started again on the next call)."""
        with self._lock:
            if self._pool is not None:
                self._pool.shutdown(wait=True, cancel_futures=True)
                self._pool = None

    def __enter__(self) -> ProcessEngine:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def __repr__(self) -> str:
        return f"ProcessEngine(workers={self.workers})"


_DEFAULT: LocalEngine | None = None
_DEFAULT_LOCK = threading.Lock()


def default_engine() -> LocalEngine:
    """The shared :class:`LocalEngine` used when no engine is given."""
    global _DEFAULT
    with _DEFAULT_LOCK:
        if _DEFAULT is None:
            _DEFAULT = LocalEngine()
        return _DEFAULT


def _is_dask_client(obj) -> bool:
    """Whether ``obj`` is a ``dask.distributed.Client`` (without importing dask)."""
    return any(c.__name__ == "Client" and c.__module__.startswith("distributed")
               for c in type(obj).__mro__)


def resolve(engine) -> Engine:
    """``engine``, or the default engine; a ParameterError if it lacks ``map_chunks``.

    A ``dask.distributed.Client`` or a scheduler address (``"tcp://host:8786"``)
    is wrapped in a new :class:`cmpmodel.dask_engine.DaskEngine` (a client is
    opened once per address and kept).

    Parameters
    ----------
    engine : Engine, dask.distributed.Client, str or None
        An engine, a Dask client or scheduler address, or None for the default local engine.
    """
    if engine is None:
        return default_engine()
    if isinstance(engine, str) or _is_dask_client(engine):
        from .dask_engine import DaskEngine  # dask is imported only there, and only now

        return DaskEngine(engine)
    if not callable(getattr(engine, "map_chunks", None)):
        raise ParameterError("engine", f"{engine!r} has no map_chunks(fn, chunks, progress=None) method")
    return engine
