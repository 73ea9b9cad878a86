"""The parameters a function reads (cmpmodel.reads): never too few, and the exact zeros of a sensitivity."""

import dataclasses
import threading
from functools import lru_cache

import numpy as np
import pytest

from cmpmodel import Params, local_sensitivity
from cmpmodel.outputs import OUTPUTS
from cmpmodel.reads import parameters_read
from cmpmodel.sensitivity import _default_parameters, _traced
from cmpmodel.sweeps import with_values

POINTS = {
    "linear": Params(),
    "linear, fast pad, sparse conditioner": Params.from_dict(
        {"process": {"pad_speed": 6.0, "carrier_speed": 1.0}, "conditioner": {"disk_radius": 0.02,
                                                                              "forgetting": 0.5}}),
    "linear, conditioner off": Params.from_dict({"conditioner": {"enabled": False}}),
    "rotary": Params.from_dict({"tool": {"kind": "rotary"}}),
    "orbital": Params.from_dict({"tool": {"kind": "orbital"}}),
}


def test_a_read_is_recorded_and_nothing_else():
    value, read = parameters_read(lambda p: p.process.pressure * p.wafer.radius ** 2, Params())
    assert read == {"process.pressure", "wafer.radius"}
    assert value == pytest.approx(Params().process.pressure * Params().wafer.radius ** 2, rel=1e-15)
    _, none = parameters_read(lambda p: p.tool.kind == "linear", Params())
    assert none == {"tool.kind"}


def test_reads_through_hash_vars_replace_and_properties_count():
    @lru_cache(maxsize=4)
    def cached(p):  # a cache keyed on the parameters reads them all through the key's hash
        return p.process.pressure

    _, read = parameters_read(cached, Params())
    assert {"friction.theta", "conditioner.delay", "pattern.removal_rate"} <= read
    _, read = parameters_read(lambda p: dict(vars(p.friction)), Params())  # a group's __dict__: all of it
    assert read >= {f"friction.{f.name}" for f in dataclasses.fields(Params().friction)}
    # replace() reads the fields it copies, not those it is given; the copy records nothing more
    _, read = parameters_read(lambda p: dataclasses.replace(p.process, pressure=1.0).pressure, Params())
    assert read == {"process.pad_speed", "process.carrier_speed"}
    # a property of Params reads the fields it is computed from
    _, read = parameters_read(lambda p: p.half_range, Params())
    assert "wafer.radius" in read and "conditioner.disk_radius" in read


def test_a_recording_copy_is_the_same_point_and_never_equal_to_a_plain_one():
    base = Params()
    seen = []
    value, _ = parameters_read(lambda p: (seen.append(p), OUTPUTS["roller_ripple"].function(p))[1], base)
    assert value == OUTPUTS["roller_ripple"].function(base)
    (rec,) = seen
    assert isinstance(rec.process, type(base.process)) and rec.process != base.process
    assert rec.to_dict() == base.to_dict()


def test_each_thread_records_its_own_reads():
    results = {}

    def work(name, fn):
        for _ in range(200):
            results.setdefault(name, set()).update(parameters_read(fn, Params())[1])

    a = threading.Thread(target=work, args=("a", lambda p: p.process.pressure))
    b = threading.Thread(target=work, args=("b", lambda p: p.friction.theta))
    a.start(), b.start(), a.join(), b.join()
    assert results == {"a": {"process.pressure"}, "b": {"friction.theta"}}


def _moves(spec, x):
    """Values to move parameter ``spec`` to from ``x``: the ends of its slider range and a small step."""
    lo = spec.slider_min if spec.slider_min is not None else spec.minimum
    hi = spec.slider_max if spec.slider_max is not None else spec.maximum
    out = {lo, hi, x * 1.01 if x != 0 else 0.01 * (hi - lo)}
    return [v for v in out if v != x and spec.minimum <= v <= spec.maximum
            and not (spec.exclusive_minimum and v == spec.minimum)]


@pytest.mark.parametrize("point", list(POINTS))
def test_a_parameter_an_output_does_not_read_does_not_move_it(point):
    # the independent check: move every parameter the trace says is not read, over its slider range,
    # and the output is the same to the last bit
    params = POINTS[point]
    specs = _default_parameters(params)
    checked = 0
    for name, output in OUTPUTS.items():
        if params.tool.kind not in output.tools or not _traced(output):
            continue
        y0, read = parameters_read(output.function, params)
        assert y0 == output.function(params) or (np.isnan(y0) and np.isnan(output.function(params)))
        for s in specs:
            if s.path in read:
                continue
            x = float(getattr(getattr(params, s.group), s.key))
            for v in _moves(s, x):
                try:
                    moved = with_values(params, {s.path: v})
                except ValueError:  # a combination the model refuses (e.g. an arm shorter than its sweep)
                    continue
                y = output.function(moved)
                assert y == y0 or (np.isnan(y) and np.isnan(y0)), (name, s.path, v, y, y0)
                checked += 1
    assert checked > 100


def test_the_roller_ripple_tornado_skips_what_it_does_not_read_and_agrees_with_every_difference():
    p = Params()
    r = local_sensitivity(p, "roller_ripple")
    unread = set(r.unread["roller_ripple"])
    # the ripple dM_r ptp(lambda_r) does not see friction's LuGre and lubrication parameters, the ring,
    # the carrier speed (a rotation keeps the area under a band, eq. 21) or the pattern
    assert {"process.carrier_speed", "friction.sigma0", "friction.mu_s", "tool.ring_pressure",
            "pattern.removal_rate"} <= unread
    assert {"process.pressure", "conditioner.delta_mu", "friction.theta", "tool.roller_radius",
            "conditioner.sweep_period"}.isdisjoint(unread)
    assert r.evaluations == 1 + 2 * (len(r.parameters) - len(unread))
    # every entry against central differences of all parameters, computed here without the trace
    y0 = OUTPUTS["roller_ripple"].function(p)
    for j, path in enumerate(r.parameters):
        x = r.parameter_values[path]
        lo, hi = with_values(p, {path: x * (1 - r.step)}), with_values(p, {path: x * (1 + r.step)})
        fn = OUTPUTS["roller_ripple"].function
        e = (fn(hi) - fn(lo)) / (2 * r.step * x) * x / y0 if x != 0 else None
        if e is None:
            continue
        e = 0.0 if abs(e) < 1e-6 else e
        assert r.values[0, j] == pytest.approx(e, abs=1e-9), path
        if path in unread:
            assert r.values[0, j] == 0.0 and e == 0.0


def test_outputs_that_read_everything_are_not_traced_and_cost_no_more():
    r = local_sensitivity(Params(), "spindle_torque")
    assert r.unread == {"spindle_torque": ()}
    assert r.evaluations == 1 + 2 * len(r.parameters)
    both = local_sensitivity(Params(), ["roller_ripple", "min_sliding_speed"])
    # a parameter one output reads is evaluated for both; the other's entry stays 0 exactly
    read_by_either = set(both.parameters) - (set(both.unread["roller_ripple"])
                                             & set(both.unread["min_sliding_speed"]))
    assert both.evaluations == 1 + 2 * len(read_by_either)
    j = both.parameters.index("process.carrier_speed")
    assert both["roller_ripple", "process.carrier_speed"] == 0.0
    assert both.values[1, j] != 0.0  # the slowest sliding speed v' - |omega'| R does read omega
