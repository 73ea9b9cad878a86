"""Serialization of model results: JSON without NaN surprises, and CSV tables.

Arrays go out as plain JSON lists (non-finite entries as ``null``); every
series endpoint can also answer ``?format=csv`` with one column per series,
the unit in the header (``t [s]``). By default a CSV holds SI values at full
precision (Python's shortest round-trip repr); ``&digits=10`` rounds them to
significant digits and ``&unit=m/s:ft/min`` (repeatable) writes every column of
SI unit ``m/s`` in ft/min instead, its header naming the unit written
(:class:`CsvOptions`). A large table or JSON document is
streamed (:class:`Streamed`): formatted and sent block by block, so an export
never exists whole in memory and a client that reads slowly holds only one
block.
"""

from __future__ import annotations

import io
import math
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Annotated, Any, Literal

import numpy as np
import orjson
from fastapi import Depends, Query
from fastapi.responses import Response, StreamingResponse

from cmpmodel import units as unit_table

from .errors import InputError, error_item

#: The ``?format=`` query parameter of every series endpoint.
Format = Literal["json", "csv"]


#: Rows of a CSV table formatted and sent at once; a smaller table is one plain response.
CSV_BLOCK_ROWS = 4096
#: Bytes of JSON above which a document is streamed one top-level entry (or series) at a time.
JSON_STREAM_BYTES = 4 * 1024 * 1024

#: Route argument for ``?format=json|csv`` (``fmt: FormatQuery = "json"``).
FormatQuery = Annotated[Format, Query(alias="format", description="json, or csv for a table")]


@dataclass(frozen=True)
class CsvOptions:
    """How a CSV table writes its numbers.

    Attributes
    ----------
    digits : int or None
        Significant digits of every float (None: full precision, the shortest text that reads back
        as the same double).
    units : mapping of str to str
        SI unit -> the unit to write its columns in (e.g. ``{"m/s": "ft/min"}``); a column whose
        unit is not a key stays SI.
    """

    digits: int | None = None
    units: Mapping[str, str] = field(default_factory=dict)


#: Full precision, SI: what ``?format=csv`` writes without further options.
SI_CSV = CsvOptions()


def csv_options(
        digits: Annotated[int | None, Query(ge=1, le=17, description="CSV only: significant digits of "
                                            "every number (default: full precision)")] = None,
        unit: Annotated[list[str] | None, Query(description="CSV only: `SI:unit` (e.g. `m/s:ft/min`, "
                                                "repeatable): write the columns of that SI unit in "
                                                "that unit; the header names it")] = None,
) -> CsvOptions:
    """The CSV options of a request's query (``&digits=``, ``&unit=``); a 422 naming a pair that is
    not ``SI unit:unit of the same quantity``."""
    pairs: dict[str, str] = {}
    si_units = set(unit_table.SI_UNITS.values())
    for item in unit or []:
        si, sep, target = item.partition(":")
        ok = sep and si in si_units and target in unit_table.UNITS and \
            unit_table.quantity_of(target) == unit_table.quantity_of(si)
        if not ok:
            raise InputError([error_item(["unit"], f"query parameter unit: {item!r} is not 'SI unit:unit' "
                                         "of one quantity", item,
                                         "SI units " + ", ".join(sorted(si_units)) + "; units "
                                         + ", ".join(unit_table.UNITS), source="query")])
        pairs[si] = target
    return CsvOptions(digits=digits, units=pairs)


#: Route argument for the CSV options (``csv: CsvQuery``), passed on to :func:`csv_response`.
CsvQuery = Annotated[CsvOptions, Depends(csv_options)]


def jsonable(obj: Any) -> Any:
    """Numpy arrays and scalars to lists and floats; NaN and ±inf to ``None``."""
    if isinstance(obj, np.ndarray):
        if obj.dtype.kind in "fc":
            if np.isfinite(obj).all():
                return obj.tolist()
            return np.where(np.isfinite(obj), obj, None).tolist()
        return obj.tolist()
    if isinstance(obj, Mapping):
        return {str(k): jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [jsonable(v) for v in obj]
    if isinstance(obj, (np.floating, float)):
        x = float(obj)
        return x if math.isfinite(x) else None
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, np.bool_):
        return bool(obj)
    return obj


def _orjson_default(obj: Any) -> Any:
    if isinstance(obj, np.ndarray):  # arrays orjson does not take as they are (strided, object dtype)
        return jsonable(obj)
    if isinstance(obj, np.generic):
        return jsonable(obj.item())
    raise TypeError(f"not JSON serializable: {type(obj).__name__}")


class FastJSONResponse(Response):
    """JSON response for large numeric payloads: compact, NaN and infinities as ``null``.

    orjson writes numpy arrays directly, some 25 times faster than converting them to lists
    for the standard library; JSON encoding was most of the server time of a time series.
    """

    media_type = "application/json"

    def render(self, content: Any) -> bytes:
        return _dumps(content)


class Streamed(StreamingResponse):
    """A streamed response that calls ``on_close`` (e.g. to free a slot of the heavy-request limit)
    once it has been sent, or has failed, or its client has gone."""

    def __init__(self, content: Iterator[bytes], media_type: str, headers: Mapping[str, str] | None = None):
        super().__init__(content, media_type=media_type, headers=headers)
        self.on_close: list[Callable[[], None]] = []

    async def __call__(self, scope, receive, send) -> None:
        try:
            await super().__call__(scope, receive, send)
        finally:
            for callback in self.on_close:
                callback()


def _csv_table(columns: Mapping[str, Sequence | np.ndarray], units: Mapping[str, str] | None,
               options: CsvOptions) -> tuple[str, list[np.ndarray], int]:
    units = units or {}
    names = list(columns)
    arrays = [np.asarray(columns[n]) for n in names]
    lengths = {len(a) for a in arrays}
    if len(lengths) > 1:
        raise ValueError(f"csv columns differ in length: {dict(zip(names, map(len, arrays), strict=True))}")
    header = []
    for i, n in enumerate(names):
        unit = units.get(n) or ""
        target = options.units.get(unit)
        if target and target != unit and arrays[i].dtype.kind in "fiu":
            arrays[i] = unit_table.from_si(arrays[i].astype(float), target)
            unit = target
        header.append(f"{n} [{unit}]" if unit else n)
    return ",".join(header) + "\n", arrays, lengths.pop() if lengths else 0


def _csv_rows(arrays: list[np.ndarray], start: int, stop: int, digits: int | None) -> str:
    out = io.StringIO()
    cols = [_column_text(a[start:stop], digits) for a in arrays]
    for row in zip(*cols, strict=True):
        out.write(",".join(row))
        out.write("\n")
    return out.getvalue()


def csv_text(columns: Mapping[str, Sequence | np.ndarray], units: Mapping[str, str] | None = None,
             options: CsvOptions = SI_CSV) -> str:
    """A CSV table, one column per entry of ``columns`` (equal lengths), units in the header; SI unless
    ``options`` say otherwise (``units``: the SI unit of each column)."""
    header, arrays, rows = _csv_table(columns, units, options)
    return header + (_csv_rows(arrays, 0, rows, options.digits) if arrays else "")


def csv_chunks(columns: Mapping[str, Sequence | np.ndarray], units: Mapping[str, str] | None = None,
               block: int = CSV_BLOCK_ROWS, options: CsvOptions = SI_CSV) -> Iterator[bytes]:
    """:func:`csv_text` as UTF-8 blocks of ``block`` rows (the header first); joined, the same bytes."""
    header, arrays, rows = _csv_table(columns, units, options)
    yield header.encode()
    if arrays:
        for start in range(0, rows, block):
            yield _csv_rows(arrays, start, min(start + block, rows), options.digits).encode()


def _float_text(x: float, digits: int | None) -> str:
    """``x`` as CSV text: empty when not finite; ``digits`` significant digits, written as the shortest
    text of the rounded value (0.6000000000000001 at 10 digits is ``0.6``)."""
    if not math.isfinite(x):
        return ""
    return repr(x) if digits is None else repr(float(f"{x:.{digits}g}"))


def _column_text(a: np.ndarray, digits: int | None = None) -> list[str]:
    if a.dtype.kind in "fc":
        return [_float_text(float(x), digits) for x in a.tolist()]
    if a.dtype.kind == "b":
        return ["true" if x else "false" for x in a.tolist()]
    return [str(x) for x in a.tolist()]


def csv_response(columns: Mapping[str, Any], units: Mapping[str, str] | None, filename: str,
                 options: CsvOptions = SI_CSV) -> Response:
    """A downloadable CSV table (see :func:`csv_text`); streamed block by block (:class:`Streamed`)
    beyond :data:`CSV_BLOCK_ROWS` rows."""
    headers = {"Content-Disposition": f'attachment; filename="{filename}"'}
    media_type = "text/csv; charset=utf-8"
    rows = max((len(v) for v in columns.values()), default=0)
    if rows <= CSV_BLOCK_ROWS:
        return Response(csv_text(columns, units, options), media_type=media_type, headers=headers)
    return Streamed(csv_chunks(columns, units, options=options), media_type=media_type, headers=headers)


def _dumps(obj: Any) -> bytes:
    return orjson.dumps(obj, default=_orjson_default,
                        option=orjson.OPT_SERIALIZE_NUMPY | orjson.OPT_NON_STR_KEYS)


def _nbytes(obj: Any) -> int:
    """Bytes of the arrays in ``obj`` (a rough size of its JSON: a float is 8 bytes, ~20 in JSON)."""
    if isinstance(obj, np.ndarray):
        return obj.nbytes
    if isinstance(obj, Mapping):
        return sum(_nbytes(v) for v in obj.values())
    if isinstance(obj, (list, tuple)):
        return sum(_nbytes(v) for v in obj) if len(obj) < 64 else 8 * len(obj)
    return 8


def json_chunks(content: Any, depth: int = 2) -> Iterator[bytes]:
    """``orjson.dumps(content)`` as FastJSONResponse writes it, in pieces: a mapping entry by entry
    (nested mappings down to ``depth`` levels), each value encoded alone; joined, the same bytes."""
    if depth <= 0 or not isinstance(content, Mapping):
        yield _dumps(content)
        return
    yield b"{"
    for i, (key, value) in enumerate(content.items()):
        yield (b"," if i else b"") + _dumps(str(key)) + b":"
        yield from json_chunks(value, depth - 1)
    yield b"}"


def json_response(content: Mapping[str, Any]) -> Response:
    """:class:`FastJSONResponse` of ``content``, streamed (:func:`json_chunks`) when its arrays hold
    more than :data:`JSON_STREAM_BYTES` / 2 bytes."""
    if _nbytes(content) * 2 <= JSON_STREAM_BYTES:
        return FastJSONResponse(content)
    return Streamed(json_chunks(content), media_type="application/json")
