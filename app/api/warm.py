"""Which numba kernels each API router needs, and the dependency that waits for them.

A request to a model route waits until the start-up warm-up
(:class:`app.warmup.Warmup`) has compiled the kernels of the modules it uses,
so that a page opened during the first start gets its answers a few seconds
later instead of an error, and no request's time budget counts compilation.
Routers not listed in either table wait for every module. Once the kernels are
ready the check costs nothing: the dependency is ``async`` and only a request
that has to wait waits in a worker thread (a synchronous dependency took a
thread-pool round trip at every request).
"""

from __future__ import annotations

import asyncio
from collections.abc import Awaitable, Callable

from fastapi import Depends, Request

#: Routers whose requests call no kernel.
NO_KERNELS = frozenset({"/health", "/parameters", "/units", "/presets", "/kinematics", "/pattern",
                        "/studies", "/batch"})  # (a batch's items wait as their routes do)
_STEADY = ("integrals", "torque", "friction")
#: Kernel modules (names of :data:`cmpmodel.KERNEL_MODULES`) by router prefix.
KERNELS_BY_ROUTER: dict[str, tuple[str, ...]] = {
    "/torques": _STEADY,
    "/integrals": ("integrals",),
    "/friction": _STEADY,
    "/conditioning": (*_STEADY, "conditioning"),
    "/lessons": (*_STEADY, "conditioning"),
    "/scene": (*_STEADY, "conditioning"),
    "/simulate": (*_STEADY, "conditioning", "simulate"),
}
#: Longest wait for the warm-up [s]; past it the request goes on and compiles what it needs itself.
WAIT_SECONDS = 600.0


def kernels_for(prefix: str) -> list:
    """The ``dependencies=`` list of the router with ``prefix``."""
    if prefix in NO_KERNELS:
        return []
    return [Depends(_waiter(KERNELS_BY_ROUTER.get(prefix)))]


def _waiter(modules: tuple[str, ...] | None) -> Callable[[Request], Awaitable[None]]:
    async def wait_for_kernels(request: Request) -> None:
        w = request.app.state.warmup
        needed = w.modules if modules is None else modules
        if not w.wait(needed, timeout=0):  # not all ready: wait off the event loop
            await asyncio.to_thread(w.wait, needed, WAIT_SECONDS)

    return wait_for_kernels
