"""Which parameters a function of :class:`~cmpmodel.Params` reads: the exact zeros of a sensitivity.

:func:`parameters_read` calls ``fn(params)`` on a copy of ``params`` whose
parameter groups record every field read from them. A parameter that the
call never read cannot have changed its result: ``fn`` evaluated with that
parameter moved (and every other the same) runs the same code on the same
values and returns the same value. :func:`cmpmodel.local_sensitivity` uses
this to give such a parameter its elasticity 0 without the two evaluations
of its central difference (at the paper example, 22 of the 34 parameters do
not enter the roller-torque ripple).

What counts as a read, so that the set is never too small:

- any read of a field (``group.key``), including those made by a dataclass's
  ``__eq__``, ``__hash__``, ``__repr__``, :func:`dataclasses.asdict` or
  :func:`dataclasses.replace` (so a function cached on its ``Params``, e.g.
  with :func:`functools.lru_cache`, reads every field through the key's hash);
- a read of a group's ``__dict__`` (``vars``, a copy, pickling) reads all of
  that group's fields.

A group built from a recording one (:func:`dataclasses.replace`) records
nothing more: the fields it copied were read when it was built, the others
were given. The recording groups are instances of subclasses of the groups:
``isinstance`` holds, and they compare unequal to plain groups, so a cache
never answers a recording call from an entry made without recording.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from typing import TypeVar

from .params import Params

R = TypeVar("R")

_READS = "_cmpmodel_reads"  # the instance's recorder: a set of "group.key", in its __dict__
_TRACED: dict[type, type] = {}


def _recording_class(cls: type) -> type:
    """The subclass of group class ``cls`` whose instances record the fields read from them."""
    sub = _TRACED.get(cls)
    if sub is not None:
        return sub
    paths = {f.name: f"{cls._group}.{f.name}" for f in dataclasses.fields(cls)}
    everything = tuple(paths.values())

    def __getattribute__(self, name: str):
        path = paths.get(name)
        if path is not None or name == "__dict__":
            reads = object.__getattribute__(self, "__dict__").get(_READS)
            if reads is not None:
                if path is None:
                    reads.update(everything)
                else:
                    reads.add(path)
        return object.__getattribute__(self, name)

    sub = type(f"Recording{cls.__name__}", (cls,), {"__getattribute__": __getattribute__,
                                                    "__module__": __name__})
    _TRACED[cls] = sub
    return sub


def _recording(params: Params, reads: set[str]) -> Params:
    """A copy of ``params`` (no new validation) whose groups add each ``"group.key"`` read to ``reads``."""
    p = object.__new__(Params)
    for f in dataclasses.fields(Params):
        group = getattr(params, f.name)
        if isinstance(group, tuple(_TRACED.values())):
            raise TypeError("params already records its reads")
        copy = object.__new__(_recording_class(type(group)))
        copy.__dict__.update(group.__dict__)
        copy.__dict__[_READS] = reads
        p.__dict__[f.name] = copy
    return p


def parameters_read(fn: Callable[[Params], R], params: Params) -> tuple[R, frozenset[str]]:
    """``fn(params)`` and the ``"group.key"`` of every parameter the call read.

    Every parameter outside the set leaves the result unchanged, whatever its value (the call never
    looked at it); the set holds those it may depend on. Thread-safe: each call has its own recorder.

    Parameters
    ----------
    fn : callable
        ``fn(params)``, a function of the parameters (an output's ``function``).
    params : Params
        The point.

    Returns
    -------
    value
        What ``fn`` returned.
    read : frozenset of str
        ``"group.key"`` of every field read.

    Examples
    --------
    >>> from cmpmodel import Params
    >>> value, read = parameters_read(lambda p: p.process.pressure * p.wafer.radius**2, Params())
    >>> sorted(read)
    ['process.pressure', 'wafer.radius']
    """
    reads: set[str] = set()
    value = fn(_recording(params, reads))
    return value, frozenset(reads)


