"""Guided lessons: data files under ``lessons/`` and the model quantities their predictions name.

A lesson is a TOML file (see ``lessons/README.md``). This module loads and
validates them and evaluates the quantities a prediction's ``check`` names, so
that the tests (and the UI, when it reveals an answer) use the model's own
numbers rather than anything written in the lesson.
"""

from __future__ import annotations

import math
import re
import tomllib
from functools import lru_cache
from pathlib import Path

from cmpmodel import PARAMETERS, Params, local_sensitivity, units
from cmpmodel.outputs import OUTPUTS, Output

from .resources import lessons_dir

LESSONS_DIR = lessons_dir()

#: plots a lesson may show (the ids of static/plots.js, and the card of static/sensitivity.js)
PLOTS = ("torque-time", "e-maps", "stribeck", "velocity-field", "trajectory", "factors", "coverage",
         "pattern", "sensitivity")


#: the outputs a prediction's ``check`` may name (each a function of Params, SI values)
QUANTITY_NAMES = ("spindle_torque", "abs_spindle_torque", "roller_torque", "platen_torque",
                  "friction_coefficient", "spindle_over_roller", "min_sliding_speed", "roller_ripple",
                  "roller_ripple_period", "roller_factor_min", "pattern_factor_at_start",
                  "planarization_time")
#: quantity name -> its entry of the output registry (callable on Params)
QUANTITIES: dict[str, Output] = {name: OUTPUTS[name] for name in QUANTITY_NAMES}


class LessonError(ValueError):
    pass


#: A quantity in a lesson's text, ``{{0.70 m/s}}`` or ``{{300 nm|pattern.contact_height}}``: the page
#: shows it in the units on screen (static/lesson_text.js, the same pattern).
QUANTITY_TAG = re.compile(r"\{\{\s*([-+]?(?:\d+\.?\d*|\.\d+)(?:e[-+]?\d+)?)\s+([^|}\s]+)\s*"
                          r"(?:\|\s*([\w.]+)\s*)?\}\}")
_SPEC_UNIT = {s.path: s.unit for s in PARAMETERS}


def quantity_tags(text: str) -> list[tuple[float, str, str | None]]:
    """The quantities written ``{{value unit}}`` or ``{{value unit|group.key}}`` in ``text``:
    (value in ``unit``, ``unit``, the parameter whose unit on screen it follows or None)."""
    return [(float(m[1]), m[2], m[3]) for m in QUANTITY_TAG.finditer(text)]


def _check_text(text: str, where: str) -> None:
    """Every ``{{...}}`` of ``text`` is a quantity of a known unit (following a parameter of its kind)."""
    if text.count("{{") != len(quantity_tags(text)):
        raise LessonError(f"{where}: write a quantity as {{{{value unit}}}} or {{{{value unit|group.key}}}}")
    for _, unit, path in quantity_tags(text):
        if unit not in units.UNITS:
            raise LessonError(f"{where}: unknown unit {unit!r} in {{{{...}}}}; "
                              f"known: {', '.join(units.UNITS)}")
        if path is not None and (path not in _SPEC_UNIT
                                 or units.quantity_of(_SPEC_UNIT[path]) != units.quantity_of(unit)):
            raise LessonError(f"{where}: {path!r} is not a parameter measured like {unit!r}")


def _need(d: dict, key: str, kind, where: str):
    if key not in d:
        raise LessonError(f"{where}: missing field {key!r}")
    if not isinstance(d[key], kind):
        raise LessonError(f"{where}.{key}: expected {getattr(kind, '__name__', kind)}")
    return d[key]


def validate(lesson: dict, where: str) -> dict:
    """Check one lesson's structure, parameters, plots and predictions; returns it."""
    for key in ("id", "title", "summary", "look"):
        _check_text(_need(lesson, key, str, where), f"{where}.{key}")
    plots = _need(lesson, "plots", list, where)
    unknown = [x for x in plots if x not in PLOTS]
    if unknown:
        raise LessonError(f"{where}.plots: unknown plot(s) {unknown}; known: {', '.join(PLOTS)}")
    if not isinstance(lesson.get("scene", False), bool):
        raise LessonError(f"{where}.scene: expected true or false")
    if "output" in lesson and lesson["output"] not in OUTPUTS:
        raise LessonError(f"{where}.output: one of {', '.join(OUTPUTS)}")
    try:
        base = Params.from_dict(lesson.get("params", {}))
    except ValueError as exc:
        raise LessonError(f"{where}.params: {exc}") from None
    preds = _need(lesson, "prediction", list, where)
    for i, pr in enumerate(preds):
        w = f"{where}.prediction[{i}]"
        _check_text(_need(pr, "question", str, w), f"{w}.question")
        choices = _need(pr, "choices", list, w)
        for j, choice in enumerate(choices):
            _check_text(str(choice), f"{w}.choices[{j}]")
        ans = _need(pr, "answer", int, w)
        if not 0 <= ans < len(choices):
            raise LessonError(f"{w}.answer: {ans} is not an index of the {len(choices)} choices")
        for key in ("explanation", "equation"):
            _check_text(_need(pr, key, str, w), f"{w}.{key}")
        start = base
        if "params" in pr:
            try:
                start = base.updated(_need(pr, "params", dict, w))
            except ValueError as exc:
                raise LessonError(f"{w}.params: {exc}") from None
        try:
            start.updated(_need(pr, "try", dict, w))
        except ValueError as exc:
            raise LessonError(f"{w}.try: {exc}") from None
        check = _need(pr, "check", dict, w)
        if check.get("quantity") not in QUANTITIES:
            raise LessonError(f"{w}.check.quantity: one of {', '.join(QUANTITIES)}")
        kinds = [k for k in ("ratio", "value") if k in check]
        if len(kinds) != 1 or len(check[kinds[0]]) != 2:
            raise LessonError(f"{w}.check: give exactly one of ratio = [min, max] or value = [min, max]")
        if ("largest" in check) != ("among" in check) or (
                "largest" in check and check["largest"] not in check["among"]):
            raise LessonError(f"{w}.check: largest = 'group.key' goes with among = [...] that lists it")
    return lesson


@lru_cache(maxsize=1)
def _load_all(directory: str) -> tuple[dict, ...]:
    lessons = []
    for path in sorted(Path(directory).glob("*.toml")):
        try:
            data = tomllib.loads(path.read_text(encoding="utf-8"))
        except tomllib.TOMLDecodeError as exc:
            raise LessonError(f"{path.name}: {exc}") from None
        lessons.append(validate(data, path.name))
    ids = [x["id"] for x in lessons]
    if len(set(ids)) != len(ids):
        raise LessonError(f"lesson ids must be unique: {ids}")
    return tuple(lessons)


def load_lessons(directory: Path = LESSONS_DIR) -> list[dict]:
    """All lessons, in file-name order, validated."""
    return list(_load_all(str(directory)))


def evaluate(lesson: dict, index: int) -> dict:
    """Model values behind prediction ``index``: before and after its change, and whether its check holds.

    "Before" is the lesson's ``params`` with the prediction's own ``params`` on top; "after" adds its ``try``.
    """
    pr = lesson["prediction"][index]
    base = Params.from_dict(lesson.get("params", {})).updated(pr.get("params", {}))
    after = base.updated(pr["try"])
    fn = QUANTITIES[pr["check"]["quantity"]]
    v0, v1 = fn(base), fn(after)
    check = pr["check"]
    if "ratio" in check:
        measured = v1 / v0 if v0 else math.inf
        lo, hi = check["ratio"]
    else:
        measured = v1
        lo, hi = check["value"]
    holds = bool(lo <= measured <= hi)
    if "largest" in check:
        holds = holds and _largest(base, check["quantity"], check["largest"], check["among"])
    return {"quantity": check["quantity"], "before": v0, "after": v1,
            "measured": measured, "kind": "ratio" if "ratio" in check else "value",
            "range": [lo, hi], "holds": holds}


def _largest(base: Params, quantity: str, largest: str, among: list[str]) -> bool:
    """Whether ``largest`` has the strictly largest |elasticity| of ``quantity`` at ``base`` among the
    parameters ``among`` (what the sensitivity card's tornado shows, docs/MODEL.md §7)."""
    result = local_sensitivity(base, [quantity], list(among))
    size = {p: abs(float(result.values[0, j])) for j, p in enumerate(result.parameters)}
    return all(size[largest] > size[p] for p in among if p != largest)
