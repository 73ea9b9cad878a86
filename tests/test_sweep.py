"""Sweeps: every value equals the output's function at that point; bad inputs name the field."""

import threading

import numpy as np
import pytest

import cmpmodel
from cmpmodel import OUTPUTS, LocalEngine, ParameterError, Params, sweep
from cmpmodel.engine import plan


def test_grid_values_equal_direct_calls_first_key_slowest():
    p = Params()
    v = [0.3, 1.0, 3.0]
    w = [0.0, 2.0, 9.0, 30.0]
    names = ["spindle_torque", "roller_torque", "friction_coefficient", "spindle_over_roller",
             "min_sliding_speed", "roller_ripple"]
    r = sweep(p, {"process.pad_speed": v, "process.carrier_speed": w}, names, engine=LocalEngine(2))
    assert r.shape == (3, 4) and len(r) == 12
    assert r.parameters == ("process.pad_speed", "process.carrier_speed") and r.outputs == tuple(names)
    assert r.units["process.pad_speed"] == "m/s" and r.units["roller_torque"] == "N·m"
    assert r.grid("process.pad_speed")[:, 0].tolist() == v  # first key slowest
    assert r.grid("process.carrier_speed")[0].tolist() == w
    for i, vi in enumerate(v):
        for j, wj in enumerate(w):
            q = p.updated({"process": {"pad_speed": vi, "carrier_speed": wj}})
            for n in names:
                expected = OUTPUTS[n](q)
                got = r.grid(n)[i, j]
                assert got == expected or (np.isnan(got) and np.isnan(expected)), (n, vi, wj)


@pytest.mark.parametrize("kind, drive, key", [("rotary", "platen_torque", "tool.platen_speed"),
                                              ("orbital", "orbital_drive_torque", "tool.orbit_speed")])
def test_other_tools_and_one_thread_agree(kind, drive, key):
    p = Params.from_dict({"tool": {"kind": kind}})
    vals = np.linspace(1.0, 40.0, 150)  # more than one chunk
    r2 = sweep(p, {key: vals}, ["spindle_torque", drive])
    r1 = sweep(p, {key: vals}, ["spindle_torque", drive], engine=LocalEngine(1))
    for n in ("spindle_torque", drive):
        assert np.array_equal(r1[n], r2[n])
    group, k = key.split(".")
    for x in vals[::37]:
        t = cmpmodel.steady_torques(p.updated({group: {k: float(x)}}))
        i = int(np.flatnonzero(vals == x)[0])
        assert r2[drive][i] == getattr(t, drive) and r2["spindle_torque"][i] == t.spindle_torque


def test_points_form_keeps_base_values_where_a_point_is_silent():
    p = Params()
    pts = [{"process.pressure": 1e4}, {"process.pressure": 3e4, "wafer.radius": 0.1}, {"wafer.radius": 0.05}]
    r = sweep(p, points=pts, outputs="roller_torque")
    assert r.shape == (3,)
    assert r["wafer.radius"].tolist() == [0.15, 0.1, 0.05]
    assert r["process.pressure"].tolist() == [1e4, 3e4, p.process.pressure]
    q = p.updated({"process": {"pressure": 3e4}, "wafer": {"radius": 0.1}})
    assert r["roller_torque"][1] == cmpmodel.steady_torques(q).roller_torque


def test_csv_and_dataframe():
    r = sweep(Params(), {"process.pressure": [1e4, 2e4]}, ["roller_torque", "roller_ripple_period"])
    lines = r.to_csv().splitlines()
    assert lines[0] == "process.pressure [Pa],roller_torque [N·m],roller_ripple_period [s]"
    row = [float(x) for x in lines[2].split(",")]
    assert row == [2e4, r["roller_torque"][1], r["roller_ripple_period"][1]]
    df = r.to_dataframe()
    assert list(df.columns) == list(r.columns) and df["roller_torque"].tolist() == r["roller_torque"].tolist()


def test_progress_reports_every_chunk():
    calls = []
    sweep(Params(), {"process.pad_speed": np.linspace(0.5, 2, 300)}, "spindle_torque",
          progress=lambda done, total: calls.append((done, total)))
    assert calls and calls[-1][0] == calls[-1][1] and [c[0] for c in calls] == list(range(1, len(calls) + 1))


@pytest.mark.parametrize("kwargs, path, says", [
    ({"vary": {"process.pad_sped": [1.0]}}, "process.pad_sped", "process.pad_speed"),
    ({"vary": {"tool.platen_speed": [1.0]}}, "tool.platen_speed", "does not apply"),
    ({"vary": {"tool.kind": ["rotary"]}}, "tool.kind", "choice parameter"),
    ({"vary": {"process.pressure": [1e4, -5.0]}}, "process.pressure", "[0, 200000] Pa"),
    ({"vary": {"process.pressure": [1e4]}, "outputs": ["roller_torq"]}, "outputs", "roller_torque"),
    ({"vary": {"process.pressure": [1e4]}, "outputs": ["platen_torque"]}, "outputs", "rotary"),
    ({"points": [{"wafer.radius": 2.0}]}, "wafer.radius", "[0.01, 0.5] m"),
    ({"vary": {"process.pressure": []}}, "process.pressure", "non-empty"),
    ({}, "vary", "exactly one"),
])
def test_bad_inputs_name_the_field(kwargs, path, says):
    kwargs.setdefault("outputs", "spindle_torque")
    with pytest.raises(ParameterError) as err:
        sweep(Params(), **kwargs)
    assert err.value.path == path and says in str(err.value)


def test_a_small_job_runs_in_the_calling_thread_and_a_large_one_on_the_pool():
    eng = LocalEngine(2)
    # the roller-ripple tornado's 25 runs at 0.5 ms each (12.5 ms): one chunk, in the calling thread
    small = plan(list(range(25)), eng, 5e-4)
    assert [len(c) for c in small] == [25]
    here = threading.current_thread().name
    assert eng.map_chunks(lambda c: threading.current_thread().name, small) == [here]
    # 200 ms of work: about four chunks per worker, on the pool's threads
    large = plan(list(range(400)), eng, 5e-4)
    assert sum(len(c) for c in large) == 400 and len(large) == 8
    names = eng.map_chunks(lambda c: threading.current_thread().name, large)
    assert all(n.startswith("cmpmodel") for n in names)
    eng.close()
