"""Field specs: the one description of a registry entry, and its one validation.

Every registry of the library (the parameter groups of :mod:`cmpmodel.params`,
the monitor's settings and sensor model) declares its fields with
:func:`spec_field`: SI unit, allowed range, slider range, description, paper
symbol and equation, defined once. :class:`Spec` is what a registry lists;
:meth:`Spec.validate` is the only validation of a single value, raising
:class:`~cmpmodel.errors.ParameterError` with the path, the value and the
allowed range. Dataclasses that mix in :class:`Validated` check every field
on construction.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from dataclasses import dataclass, field
from typing import Any, ClassVar

from .errors import ParameterError


@dataclass(frozen=True)
class Spec:
    """Metadata of one field of a registry (read-only)."""

    group: str
    key: str
    type: str  # "float" | "int" | "bool" | "choice"
    default: Any
    unit: str  # SI unit symbol, one of units.UNITS ("1" for dimensionless)
    minimum: float | None
    maximum: float | None
    description: str
    symbol: str = ""  # the paper's symbol, in plain text / unicode
    equation: str = ""  # where the paper (or the model document) uses it
    display_unit: str = ""  # the engineer's unit, for the UI's units switch
    slider_min: float | None = None
    slider_max: float | None = None
    scale: str = "linear"  # slider scale: "linear" | "log"
    nullable: bool = False
    null_meaning: str = ""
    choices: tuple[str, ...] = ()
    tools: tuple[str, ...] = ()  # tool kinds the field applies to; empty: every kind
    exclusive_minimum: bool = False

    def applies_to(self, tool_kind: str) -> bool:
        return not self.tools or tool_kind in self.tools

    @property
    def path(self) -> str:
        return f"{self.group}.{self.key}" if self.group else self.key

    def range_text(self) -> str:
        """The allowed values as text, e.g. ``[0, 200000] Pa`` or ``(0, 100]``."""
        if self.type == "bool":
            return "true or false"
        if self.type == "choice":
            return "one of " + ", ".join(repr(c) for c in self.choices)
        unit = "" if self.unit == "1" else f" {self.unit}"
        lo = "(" if self.exclusive_minimum else "["
        text = f"{lo}{self.minimum:g}, {self.maximum:g}]{unit}"
        if self.type == "int":
            text = "an integer in " + text
        if self.nullable:
            text += f" or null ({self.null_meaning})"
        return text

    def as_dict(self) -> dict[str, Any]:
        d = dataclasses.asdict(self)
        d["path"] = self.path
        d["choices"] = list(self.choices)
        d["tools"] = list(self.tools)
        d["range_text"] = self.range_text()
        return d

    def validate(self, value: Any) -> Any:
        """``value`` checked against this spec (ints of int fields as ``int``, numbers as ``float``).

        Raises :class:`ParameterError` naming :attr:`path`, the value and the allowed range.
        """
        def fail(message: str):
            raise ParameterError(self.path, message, value=value, allowed=self.range_text())

        if value is None:
            if self.nullable:
                return None
            fail(f"null is not allowed; allowed: {self.range_text()}")
        if self.type == "bool":
            if not isinstance(value, bool):
                fail(f"expected true or false, got {value!r}")
            return value
        if self.type == "choice":
            if not isinstance(value, str) or value not in self.choices:
                fail(f"got {value!r}; allowed: {self.range_text()}")
            return value
        if isinstance(value, bool) or not isinstance(value, (int, float)) and not hasattr(value, "__float__"):
            fail(f"expected a number, got {value!r}; allowed: {self.range_text()}")
        try:
            x = float(value)
        except (TypeError, ValueError):
            fail(f"expected a number, got {value!r}; allowed: {self.range_text()}")
        if not math.isfinite(x):
            fail(f"got {value!r}, which is not a finite number; allowed: {self.range_text()}")
        if self.type == "int":
            if x != int(x):
                fail(f"expected an integer, got {value!r}; allowed: {self.range_text()}")
            x = int(x)
        below = x <= self.minimum if self.exclusive_minimum else x < self.minimum
        if below or x > self.maximum:
            fail(f"got {value!r}, outside the allowed range {self.range_text()}")
        return x


def spec_field(default, unit, lo, hi, description, symbol="", equation="", *, display=None, slider=None,
               scale="linear", type_="float", nullable=False, null_meaning="", choices=(), tools=(),
               exclusive_minimum=False):
    """A dataclass field carrying its :class:`Spec` (group and key are filled in by :func:`specs`).

    Parameters
    ----------
    default : object
        Default value (SI).
    unit : str
        SI unit symbol (``"1"`` for dimensionless).
    lo, hi : float or None
        Allowed range (None for booleans and choices).
    description : str
        One or two sentences for the UI and the API.
    symbol : str, optional
        The paper's symbol.
    equation : str, optional
        Where the paper or the model document uses it.
    display : str, optional
        The engineer's display unit (default: ``unit``).
    slider : tuple of float, optional
        Slider range of the UI (default: none).
    scale : {'linear', 'log'}, optional
        Slider scale.
    type_ : {'float', 'int', 'bool', 'choice'}, optional
        Kind of value.
    nullable : bool, optional
        Whether null is allowed.
    null_meaning : str, optional
        What null stands for.
    choices : tuple of str, optional
        Allowed values of a choice.
    tools : tuple of str, optional
        Tool kinds the field applies to (empty: every kind).
    exclusive_minimum : bool, optional
        Whether ``lo`` itself is excluded.
    """
    spec = Spec(group="", key="", type=type_, default=default, unit=unit, minimum=lo, maximum=hi,
                description=description, symbol=symbol, equation=equation, display_unit=display or unit,
                slider_min=slider[0] if slider else None, slider_max=slider[1] if slider else None,
                scale=scale, nullable=nullable, null_meaning=null_meaning, choices=tuple(choices),
                tools=tuple(tools), exclusive_minimum=exclusive_minimum)
    return field(default=default, metadata={"spec": spec})


def flag_field(default, description, equation="", tools=()):
    """A true/false field.

    Parameters
    ----------
    default : bool
        Default value.
    description : str
        What the flag switches.
    equation : str, optional
        Where the paper or the model document uses it.
    tools : tuple of str, optional
        Tool kinds it applies to (empty: every kind).
    """
    return spec_field(default, "1", None, None, description, "", equation, type_="bool", tools=tools)


def specs(cls, group: str | None = None) -> tuple[Spec, ...]:
    """The specs of the fields of dataclass ``cls`` (its ``_group`` unless ``group`` is given).

    Parameters
    ----------
    cls : type
        A dataclass whose fields are :func:`spec_field`.
    group : str, optional
        Registry name, the first part of each path (default: ``cls._group``).
    """
    return _specs(cls, getattr(cls, "_group", "") if group is None else group)


@functools.cache
def _specs(cls, group: str) -> tuple[Spec, ...]:
    # a class's fields never change: built once (every construction of a group validates with them)
    return tuple(dataclasses.replace(f.metadata["spec"], group=group, key=f.name)
                 for f in dataclasses.fields(cls) if "spec" in f.metadata)


class Validated:
    """Mixin of frozen dataclasses whose fields are :func:`spec_field`: validated on construction.

    ``_group`` names the registry, the first part of every error's path.
    """

    _group: ClassVar[str] = ""

    def __post_init__(self):
        for s in specs(type(self)):
            object.__setattr__(self, s.key, s.validate(getattr(self, s.key)))

    @classmethod
    def specs(cls) -> tuple[Spec, ...]:
        return specs(cls)
