"""Compile the numba kernels in a background thread; requests wait for the kernels they need.

On the first start after an install numba's on-disk cache is empty and
compiling every kernel takes tens of seconds; afterwards loading them takes
about a second. :class:`Warmup` compiles module by module, in the order a page
opening at once needs them (:data:`cmpmodel.KERNEL_MODULES`), and keeps an
event per module: a request that needs a module's kernels waits for that
event (:meth:`Warmup.wait`) instead of compiling them itself, so that no time
budget of a request ever counts compilation. ``/api/health`` reports the
progress and an estimate of the time left, which the page shows as
"preparing the model".
"""

from __future__ import annotations

import logging
import threading
import time

log = logging.getLogger("cmp_explorer")

#: Measured compile time of each module's kernels with an empty numba cache on a 2-core machine [s]
#: (the relative weights give the estimate of the time left; the first module done rescales them).
COMPILE_SECONDS = {"integrals": 1.0, "torque": 2.5, "friction": 1.0, "conditioning": 14.0, "pattern": 0.0,
                   "simulate": 4.0, "monitor": 12.0, "belt": 3.0}


class Warmup:
    """State of the start-up compilation (``done`` is set when it has finished, well or not)."""

    def __init__(self, modules: tuple[str, ...] | None = None) -> None:
        if modules is None:
            from cmpmodel import KERNEL_MODULES as modules
        self.modules = tuple(modules)
        self.ready = {m: threading.Event() for m in self.modules}
        self.done = threading.Event()
        self.error: str | None = None
        self.seconds: float | None = None
        self.started: float | None = None
        self._module_seconds: dict[str, float] = {}
        self._thread: threading.Thread | None = None

    def start(self) -> None:
        """Run :func:`cmpmodel.warmup` in a daemon thread (once)."""
        if self._thread is None:
            self.started = time.perf_counter()
            self._thread = threading.Thread(target=self._run, name="cmpmodel-warmup", daemon=True)
            self._thread.start()

    def skip(self) -> None:
        """Mark as done without compiling (kernels then compile on first use)."""
        for event in self.ready.values():
            event.set()
        self.done.set()

    def wait(self, modules, timeout: float | None = None) -> bool:
        """Block until the kernels of ``modules`` are ready (or the warm-up ended); True if they are."""
        deadline = None if timeout is None else time.monotonic() + timeout
        for m in modules:
            event = self.ready.get(m)
            if event is None:
                continue
            left = None if deadline is None else max(0.0, deadline - time.monotonic())
            if not event.wait(left):
                return False
        return True

    def status(self) -> dict:
        """Progress: ``warm``, modules ``ready`` and ``pending``, seconds elapsed and estimated left."""
        ready = [m for m in self.modules if self.ready[m].is_set()]
        pending = [m for m in self.modules if not self.ready[m].is_set()]
        elapsed = None if self.started is None else time.perf_counter() - self.started
        left = 0.0
        if pending:
            scale = 1.0  # measured speed of this machine against the table, from what is done so far
            done_ref = sum(COMPILE_SECONDS.get(m, 1.0) for m in self._module_seconds)
            if done_ref > 0.5:
                scale = sum(self._module_seconds.values()) / done_ref
            left = scale * sum(COMPILE_SECONDS.get(m, 1.0) for m in pending)
        return {"warm": self.done.is_set() and self.error is None, "ready": ready, "pending": pending,
                "elapsed_seconds": elapsed, "estimated_seconds_left": left}

    def _run(self) -> None:
        t0 = time.perf_counter()
        last = [t0]

        def on_ready(name: str) -> None:
            now = time.perf_counter()
            self._module_seconds[name] = now - last[0]
            last[0] = now
            self.ready[name].set()

        try:
            import cmpmodel

            cmpmodel.warmup(self.modules, on_ready=on_ready)
        except Exception as exc:  # the server keeps working; kernels compile on first use instead
            self.error = f"{type(exc).__name__}: {exc}"
            log.warning("kernel warm-up failed: %s", self.error)
        finally:
            self.seconds = time.perf_counter() - t0
            for event in self.ready.values():  # never leave a request waiting
                event.set()
            self.done.set()
