"""What the what-if routes (sweep, sensitivity) share: the 422 of a library error, the server's
limits on a study, and the registry labels the UI draws next to the numbers.

:class:`cmpmodel.ParameterError` carries the dotted ``path`` of the offending input, the
``value`` given and the ``allowed`` values; :func:`study_errors` places it in the request body
from those attributes (a varied parameter, an output of the list, a range) and gives it the one
error shape of :mod:`app.api.errors`.
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from contextlib import contextmanager
from typing import Any

from cmpmodel import OUTPUTS, ParameterError
from cmpmodel.engine import Cancelled, Engine, default_engine
from cmpmodel.params import PARAMETER_BY_PATH

from .errors import InputError, error_item, from_value_error

#: Chunks handed to the engine per worker thread: small enough that a study past its time limit
#: stops within a few chunks, large enough that each chunk still runs one batched torque kernel.
CHUNKS_PER_WORKER = 4


class StudyTimeout(Exception):
    """A study ran past the server's ``max_sweep_seconds``."""


class DeadlineEngine:
    """An engine that stops starting chunks once ``seconds`` have passed since it was made.

    It hands the chunks to ``inner`` (default :func:`cmpmodel.engine.default_engine`) and asks for
    :data:`CHUNKS_PER_WORKER` times as many chunks as ``inner`` has workers, so a long study is cut
    short at a fine grain; chunks already running finish. Results do not depend on the chunking.
    """

    def __init__(self, seconds: float, inner: Engine | None = None):
        self.inner = inner or default_engine()
        self.workers = self.inner.workers * CHUNKS_PER_WORKER
        self.seconds = float(seconds)
        self.deadline = time.monotonic() + self.seconds
        self.expired = threading.Event()

    def map_chunks(self, fn: Callable[[Any], Any], chunks: Sequence[Any], progress=None) -> list[Any]:
        if getattr(self.inner, "remote", False):
            return self._map_remote(fn, chunks, progress)

        def timed(chunk):
            if self.expired.is_set() or time.monotonic() > self.deadline:
                self.expired.set()
                raise StudyTimeout
            return fn(chunk)
        return self.inner.map_chunks(timed, chunks, progress)

    def _map_remote(self, fn, chunks, progress):
        """On a cluster the chunks go out as they are (picklable); the clock is checked as each
        result comes back, and the cluster engine cancels the rest once it has run out."""
        def timed_progress(done, total):
            if time.monotonic() > self.deadline:
                self.expired.set()
                raise StudyTimeout
            if progress is not None:
                progress(done, total)

        try:
            return self.inner.map_chunks(fn, chunks, timed_progress)
        except Cancelled:
            if self.expired.is_set():
                raise StudyTimeout from None
            raise


class _Checked(Exception):
    """A study passed its checks and asked for its first evaluations (:func:`check_study`)."""


class _CheckOnly:
    """An engine that evaluates nothing: a study run on it stops at its first batch (:func:`check_study`)."""

    workers = 1

    def map_chunks(self, fn: Callable[[Any], Any], chunks: Sequence[Any], progress=None) -> list[Any]:
        raise _Checked


def check_study(compute: Callable[[Engine], Any]) -> None:
    """Run the checks of a study without computing it: ``compute(engine)`` (a sweep or sensitivity
    analysis in its :func:`study_errors`) on an engine that stops it when it asks for its first
    evaluations, so the study validates its input exactly as when it computes (a 422 for bad
    input). Checks tied to each point's own parameter set (made while the points are evaluated)
    are not part of it."""
    try:
        compute(_CheckOnly())
    except _Checked:
        pass


def point_limit_error(group: str, key: str, count: int, limit: int, what: str) -> InputError:
    """The 422 of a study of ``count`` points (``what``: how they came about), more than the
    server's ``max_sweep_points`` (``limit``)."""
    field = f"{group}.{key}"
    return InputError([error_item([group, key], f"{field}: {what}; the server's limit is "
                                  f"{limit:,} points (setting max_sweep_points, environment variable "
                                  "CMP_EXPLORER_MAX_SWEEP_POINTS)", count, f"at most {limit:,} points")])


@contextmanager
def study_errors(group: str, options: Mapping[str, Any], seconds: float) -> Iterator[None]:
    """Turn a :class:`ParameterError`, a ``ValueError`` or a :class:`StudyTimeout` of a study into a
    422 inside the option group ``group`` (``"sweep"``, ``"sensitivity"``) of the body."""
    try:
        yield
    except StudyTimeout:
        raise InputError([error_item(
            [group], f"{group}: the computation took longer than the server's limit of {seconds:g} s "
            "(setting max_sweep_seconds); use fewer points, parameters, samples or cheaper outputs",
            allowed=f"a study that computes within {seconds:g} s")]) from None
    except ParameterError as exc:
        raise parameter_error(exc, group, options) from None
    except ValueError as exc:  # a model function's check that is not tied to one input
        raise from_value_error(exc, {group: dict(options)}) from None


def parameter_error(exc: ParameterError, group: str, options: Mapping[str, Any]) -> InputError:
    """The 422 of ``exc`` at the body location of its ``path`` inside ``options``."""
    inner = _locate(exc.path, exc.value, options)
    own = inner is not None
    if not own:  # a rule tying several values together (e.g. a radial arm longer than the half-range)
        inner = next(([k] for k in ("vary", "points", "parameters") if options.get(k) is not None), [])
    loc = [group, *inner]
    field = error_item(loc, "")["field"]
    msg = f"{field}: {exc.message if own else str(exc)}"
    given = {"value": exc.value} if exc.has_value else {}
    return InputError([error_item(loc, msg, allowed=exc.allowed or None, **given)])


def _locate(path: str, value: Any, options: Mapping[str, Any]) -> list | None:
    """Where in the option group the library's error ``path`` points (None: no single input)."""
    if path == "outputs":
        return ["outputs", *_index(options.get("outputs"), value)]
    if path.startswith("points[") and path.endswith("]") and path[7:-1].isdigit():
        return ["points", int(path[7:-1])]
    if path.startswith("ranges."):
        return ["ranges", path[len("ranges."):]]
    if path in options:  # an option itself: vary, points, parameters, ranges, samples, seed, step
        return [path]
    vary = options.get("vary") or {}
    if path in vary:
        return ["vary", path, *_index(vary[path], value)]
    for i, point in enumerate(options.get("points") or []):
        if path in point and (value == path or point[path] == value):
            return ["points", i, path]
    if path in (options.get("ranges") or {}):
        return ["ranges", path]
    names = options.get("parameters") or []
    if path in names:
        return ["parameters", names.index(path)]
    return None


def _index(items: Sequence | None, value: Any) -> list[int]:
    for i, x in enumerate(items or ()):
        if type(x) is type(value) and x == value:
            return [i]
    return []


# --------------------------------------------------------------------------- labels
def parameter_info(paths: Sequence[str]) -> dict[str, dict[str, Any]]:
    """Registry labels of each parameter: symbol, description, its first sentence, units, equation."""
    out = {}
    for path in paths:
        s = PARAMETER_BY_PATH[path]
        out[path] = {"symbol": s.symbol, "description": s.description,
                     "summary": _first_sentence(s.description), "unit": s.unit,
                     "display_unit": s.display_unit, "equation": s.equation, "scale": s.scale}
    return out


def output_info(names: Sequence[str]) -> dict[str, dict[str, Any]]:
    """Registry labels of each output: label, unit, equation."""
    return {n: {"label": OUTPUTS[n].label, "unit": OUTPUTS[n].unit, "equation": OUTPUTS[n].equation}
            for n in names}


def units_of_study(parameters: Sequence[str], outputs: Sequence[str]) -> dict[str, str]:
    units = {p: PARAMETER_BY_PATH[p].unit for p in parameters}
    units.update({o: OUTPUTS[o].unit for o in outputs})
    return units


def _first_sentence(text: str) -> str:
    head, dot, _ = text.partition(". ")
    return head + ("." if dot or not head.endswith(".") else "")


def elasticity_reason(output: str, path: str, value: float | None, kind: str, span: float,
                      unread: bool = False) -> str:
    """One line saying what the local sensitivity of ``output`` to ``path`` means, and where the
    parameter and the output enter the model (the registry's equations); ``unread``: the model does
    not use the parameter for the output at this setting."""
    o, s = OUTPUTS[output], PARAMETER_BY_PATH[path]
    sym = s.symbol or path
    label = o.label or output
    where = f"{sym}: {s.equation}; {label}: {o.equation}" if s.equation else f"{label}: {o.equation}"
    if value is None or not math.isfinite(value):
        return f"{label} is zero or undefined at this point, so it has no relative change ({where})."
    if value == 0 and unread:
        return (f"{label} does not depend on {sym} at this setting: the model does not use it there "
                f"({_first_sentence(s.description).rstrip('.')}).")
    if value == 0:
        return f"{label} does not change with {sym} ({_first_sentence(s.description).rstrip('.')})."
    if kind == "range":
        unit = "" if s.unit == "1" else f" {s.unit}"
        return (f"{sym} is 0 here: over its slider span of {span:g}{unit}, {label} changes by "
                f"{100 * value:+.3g} % (linearized; {where}).")
    return f"1 % more {sym} changes {label} by {value:+.3g} % ({where})."
