"""Torque logs: the measured (or synthesized) series the monitor reads, and their CSV form.

A :class:`TorqueLog` holds one row per sample in SI units: time, roller and
(optionally) spindle torque, and the settings of the sample (pressure, pad
and carrier speed); a recipe change is the sample where a new setting first
appears. :func:`read_csv` and :func:`write_csv` convert it from and to CSV
text with the header :data:`CSV_COLUMNS`; a CSV that cannot be read raises
:class:`CsvError` naming the line and the column.
"""

from __future__ import annotations

import csv
import io
import math
from dataclasses import dataclass

import numpy as np

from ..errors import ParameterError

#: Columns of a torque log, in order (SI units).
CSV_COLUMNS = ("time_s", "roller_torque_Nm", "spindle_torque_Nm", "pressure_Pa", "pad_speed_mps",
               "carrier_speed_radps")


class CsvError(ParameterError):
    """A torque-log CSV that cannot be read; names the line (1 = header) and the column.

    A :class:`~cmpmodel.errors.ParameterError` of the input ``"csv"``;
    ``str(err)`` is ``"csv line <line>, column '<column>': <message>"`` (the
    parts that are known), and ``line``, ``column`` and ``reason`` (the
    message) are attributes.
    """

    def __init__(self, message: str, line: int | None = None, column: str | None = None, *,
                 allowed: str = ""):
        super().__init__("csv", message, allowed=allowed)
        where = []
        if line is not None:
            where.append(f"line {line}")
        if column is not None:
            where.append(f"column {column!r}")
        if where:
            self.args = (f"csv {', '.join(where)}: {message}",)
        self.line = line
        self.column = column
        self.reason = message

    def __reduce__(self):  # picklable with its line and column
        return (CsvError, (self.reason, self.line, self.column), {"allowed": self.allowed})


@dataclass(frozen=True)
class TorqueLog:
    """A measured (or synthesized) torque log: one row per sample, SI units.

    ``spindle_torque`` may be None (no spindle sensor) or contain NaN for
    missing samples. Settings are per sample; a recipe change is the sample
    where a new value first appears.
    """

    t: np.ndarray  # [s], strictly increasing
    roller_torque: np.ndarray  # [N·m]
    pressure: np.ndarray  # [Pa]
    pad_speed: np.ndarray  # [m/s]
    carrier_speed: np.ndarray  # [rad/s]
    spindle_torque: np.ndarray | None = None  # [N·m]
    conditioner_on: np.ndarray | None = None  # disk down per sample (not in the CSV); None: always

    def __post_init__(self):
        t = _column("t", self.t)
        n = t.size
        if n < 2:
            raise ParameterError("t", f"a torque log needs at least 2 samples, got {n}")
        if not np.all(np.isfinite(t)):
            raise ParameterError("t", "sample times must be finite [s]")
        bad = np.nonzero(np.diff(t) <= 0)[0]
        if bad.size:
            j = int(bad[0]) + 1
            raise ParameterError(f"t[{j}]", f"sample times must be strictly increasing; got {float(t[j])!r} "
                                 f"after {float(t[j - 1])!r} s", value=float(t[j]))
        object.__setattr__(self, "t", t)
        for name, lo in (("roller_torque", None), ("pressure", 0.0), ("pad_speed", 0.0),
                         ("carrier_speed", 0.0)):
            a = _column(name, getattr(self, name), n)
            _finite(name, a, lo)
            object.__setattr__(self, name, a)
        if self.spindle_torque is not None:
            a = _column("spindle_torque", self.spindle_torque, n)
            if np.any(np.isinf(a)):
                raise ParameterError("spindle_torque", "values must be finite numbers or missing (NaN) [N·m]")
            object.__setattr__(self, "spindle_torque", None if np.all(np.isnan(a)) else a)
        if self.conditioner_on is not None:
            a = np.asarray(self.conditioner_on)
            if a.ndim == 0:
                a = np.full(n, bool(a))
            if a.shape != (n,) or a.dtype.kind not in "bui":
                raise ParameterError("conditioner_on", f"expected {n} true/false values (as many as t)")
            object.__setattr__(self, "conditioner_on", np.ascontiguousarray(a.astype(bool)))

    @property
    def size(self) -> int:
        return int(self.t.size)

    def to_csv(self) -> str:
        """The log as CSV text with the header :data:`CSV_COLUMNS` (empty spindle cells when missing)."""
        return write_csv(self)


def _column(name: str, value, n: int | None = None) -> np.ndarray:
    a = np.asarray(value, dtype=float)
    if a.ndim == 0 and n is not None:
        a = np.full(n, float(a))
    if a.ndim != 1:
        raise ParameterError(name, f"expected a 1-D series, got shape {a.shape}")
    if n is not None and a.size != n:
        raise ParameterError(name, f"expected {n} samples (as many as t), got {a.size}")
    return np.ascontiguousarray(a)


def _finite(name: str, a: np.ndarray, lo: float | None) -> None:
    bad = ~np.isfinite(a) if lo is None else ~(np.isfinite(a) & (a >= lo))
    if np.any(bad):
        j = int(np.argmax(bad))
        rng = "a finite number" if lo is None else f"a finite number >= {lo:g}"
        raise ParameterError(f"{name}[{j}]", f"got {float(a[j])!r}; allowed: {rng}", value=float(a[j]),
                             allowed=rng)


def write_csv(log: TorqueLog) -> str:
    """CSV text of a torque log: header :data:`CSV_COLUMNS`, one row per sample, SI units, full precision.

    Parameters
    ----------
    log : TorqueLog
        The log to write.
    """
    out = io.StringIO()
    out.write(",".join(CSV_COLUMNS) + "\n")
    sp = log.spindle_torque
    cols = [log.t, log.roller_torque, sp, log.pressure, log.pad_speed, log.carrier_speed]
    texts = []
    for c in cols:
        if c is None:
            texts.append([""] * log.size)
        else:
            texts.append(["" if not math.isfinite(x) else repr(x) for x in c.tolist()])
    for row in zip(*texts):
        out.write(",".join(row))
        out.write("\n")
    return out.getvalue()


def read_csv(text: str | bytes, *, max_bytes: int | None = None, max_rows: int | None = None) -> TorqueLog:
    """Read a torque log from CSV text with a header row naming :data:`CSV_COLUMNS` (any order).

    Parameters
    ----------
    text : str or bytes
        The CSV document (UTF-8 if bytes). Extra columns are ignored; the
        spindle column may be absent or have empty cells.
    max_bytes : int, optional
        Largest accepted size of the document [bytes].
    max_rows : int, optional
        Largest accepted number of data rows.

    Returns
    -------
    TorqueLog

    Raises
    ------
    CsvError
        Naming the line (the header is line 1) and the column: file too large,
        missing column, non-numeric or negative value, time not increasing.
    """
    size = len(text) if isinstance(text, bytes) else len(text.encode("utf-8"))
    if max_bytes is not None and size > max_bytes:
        raise CsvError(f"file too large: {size} bytes; allowed: at most {max_bytes} bytes",
                       allowed=f"at most {max_bytes} bytes")
    if isinstance(text, bytes):
        try:
            text = text.decode("utf-8-sig")
        except UnicodeDecodeError as exc:
            raise CsvError(f"not UTF-8 text (byte {exc.start})") from None
    text = text.lstrip("\ufeff")
    reader = csv.reader(io.StringIO(text))
    try:
        header = next(reader)
    except StopIteration:
        raise CsvError("empty file; expected a header row " + ",".join(CSV_COLUMNS), line=1) from None
    except csv.Error as exc:
        raise CsvError(str(exc), line=1) from None
    names = [h.strip() for h in header]
    index = {}
    for j, h in enumerate(names):
        if h in index:
            raise CsvError(f"column {h!r} appears twice", line=1, column=h)
        index[h] = j
    required = [c for c in CSV_COLUMNS if c != "spindle_torque_Nm"]
    for c in required:
        if c not in index:
            raise CsvError(f"missing column; the header must name {', '.join(CSV_COLUMNS)} "
                           "(spindle_torque_Nm may be left empty)", line=1, column=c)
    cols: dict[str, list[float]] = {c: [] for c in CSV_COLUMNS}
    has_spindle = "spindle_torque_Nm" in index
    prev_t = -math.inf
    line = 1
    try:
        for row in reader:
            line = reader.line_num
            if not row or all(not x.strip() for x in row):
                continue
            if max_rows is not None and len(cols["time_s"]) >= max_rows:
                raise CsvError(f"too many rows; allowed: at most {max_rows} samples", line=line,
                               allowed=f"at most {max_rows} samples")
            for c in CSV_COLUMNS:
                if c == "spindle_torque_Nm" and not has_spindle:
                    cols[c].append(math.nan)
                    continue
                j = index[c]
                cell = row[j].strip() if j < len(row) else ""
                if cell == "":
                    if c == "spindle_torque_Nm":
                        cols[c].append(math.nan)
                        continue
                    raise CsvError("empty value; expected a number", line=line, column=c)
                try:
                    x = float(cell)
                except ValueError:
                    raise CsvError(f"not a number: {cell[:40]!r}", line=line, column=c) from None
                if not math.isfinite(x):
                    raise CsvError(f"not a finite number: {cell[:40]!r}", line=line, column=c)
                if c in ("pressure_Pa", "pad_speed_mps", "carrier_speed_radps") and x < 0:
                    raise CsvError(f"negative value {x!r}; allowed: >= 0", line=line, column=c,
                                   allowed=">= 0")
                if c == "time_s":
                    if x <= prev_t:
                        raise CsvError(f"time not increasing: {x!r} s after {prev_t!r} s",
                                       line=line, column=c)
                    prev_t = x
                cols[c].append(x)
    except csv.Error as exc:  # raised reading the failing row: its line, not the last good one
        raise CsvError(str(exc), line=reader.line_num) from None
    if len(cols["time_s"]) < 2:
        raise CsvError(f"at least 2 data rows are needed, got {len(cols['time_s'])}", line=line)
    return TorqueLog(t=np.array(cols["time_s"]), roller_torque=np.array(cols["roller_torque_Nm"]),
                     spindle_torque=np.array(cols["spindle_torque_Nm"]),
                     pressure=np.array(cols["pressure_Pa"]),
                     pad_speed=np.array(cols["pad_speed_mps"]),
                     carrier_speed=np.array(cols["carrier_speed_radps"]))
