"""Tests of cmpmodel.monitor: torque logs and CSV, the regression model, the RLS estimates, the static fit.

Detection (delays, false alarms) is in test_monitor_detection.py. Synthetic
runs come from cmpmodel.simulate through monitor.synthesize, so the truth
(mu_c(t), the conditioning factors, the events) is known exactly.
"""

from __future__ import annotations

import csv
import dataclasses
import math
import pickle

import numpy as np
import pytest

from cmpmodel import Params, conditioning, pattern, torque
from cmpmodel import monitor as mon
from cmpmodel._kernels import bands, linalg, plain_python, rls, sdft
from cmpmodel._kernels import monitor as kernel
from cmpmodel._kernels import monitor_types as kt
from cmpmodel.errors import ParameterError
from cmpmodel.simulate import RecipeStep, simulate
from tests.conftest import steady_torques_at

P0 = Params()
#: a recipe with an idle step (no pressure) and changes of pressure and both speeds
RECIPE = [RecipeStep(5.0, 0.0, 1.016, 2.09), RecipeStep(40.0, 20684.0, 1.016, 2.09),
          RecipeStep(40.0, 27579.0, 1.3, 3.0), RecipeStep(40.0, 13789.0, 0.7, 1.2)]


def _log(n=50, dt=0.01, **over):
    t = np.arange(n) * dt
    cols = dict(t=t, roller_torque=50.0 + np.sin(t), spindle_torque=6.0 + np.cos(t),
                pressure=np.full(n, 2e4), pad_speed=np.full(n, 1.0), carrier_speed=np.full(n, 2.0))
    cols.update(over)
    return mon.TorqueLog(**cols)


# --------------------------------------------------------------------------- CSV
def test_csv_round_trip_keeps_every_value_exactly():
    log = _log()
    back = mon.read_csv(log.to_csv())
    for name in ("t", "roller_torque", "spindle_torque", "pressure", "pad_speed", "carrier_speed"):
        np.testing.assert_array_equal(getattr(back, name), getattr(log, name))
    assert log.to_csv().splitlines()[0] == ",".join(mon.CSV_COLUMNS)


def test_csv_spindle_column_may_be_empty_or_absent_and_columns_in_any_order():
    log = _log(spindle_torque=None)
    text = log.to_csv()
    assert text.splitlines()[1].split(",")[2] == ""
    assert mon.read_csv(text).spindle_torque is None
    rows = ["carrier_speed_radps,extra,time_s,pad_speed_mps,pressure_Pa,roller_torque_Nm",
            "2.0,x,0.0,1.0,20000,50", "2.0,y,0.1,1.0,20000,51"]
    back = mon.read_csv("\n".join(rows) + "\n")
    np.testing.assert_array_equal(back.roller_torque, [50.0, 51.0])
    assert back.spindle_torque is None
    # a partly empty spindle column: missing samples are NaN
    rows = [",".join(mon.CSV_COLUMNS), "0,50,6,2e4,1,2", "0.1,50,,2e4,1,2"]
    sp = mon.read_csv("\n".join(rows)).spindle_torque
    assert sp[0] == 6.0 and math.isnan(sp[1])


@pytest.mark.parametrize("rows, line, column, words", [
    (["time_s,roller_torque_Nm,pressure_Pa,pad_speed_mps", "0,1,2,3"], 1, "carrier_speed_radps",
     "missing column"),
    ([",".join(mon.CSV_COLUMNS), "0,50,6,2e4,1,2", "0.1,fifty,6,2e4,1,2"], 3, "roller_torque_Nm",
     "not a number"),
    ([",".join(mon.CSV_COLUMNS), "0,50,6,2e4,1,2", "0.1,50,6,2e4,1,2", "0.1,50,6,2e4,1,2"], 4, "time_s",
     "time not increasing"),
    ([",".join(mon.CSV_COLUMNS), "0,50,6,2e4,1,2", "0.1,50,6,-5,1,2"], 3, "pressure_Pa", "negative"),
    ([",".join(mon.CSV_COLUMNS), "0,50,6,2e4,1,2", "0.1,50,6,2e4,,2"], 3, "pad_speed_mps", "empty"),
    ([",".join(mon.CSV_COLUMNS), "0,50,6,2e4,1,2", "0.1,50,6,2e4,1,inf"], 3, "carrier_speed_radps",
     "finite"),
])
def test_csv_errors_name_the_line_and_the_column(rows, line, column, words):
    with pytest.raises(mon.CsvError) as exc:
        mon.read_csv("\n".join(rows) + "\n")
    assert exc.value.line == line and exc.value.column == column
    assert words in str(exc.value) and f"line {line}" in str(exc.value) and column in str(exc.value)


@pytest.mark.parametrize("good_rows", [0, 1, 3])
def test_csv_syntax_errors_name_the_line_of_the_bad_field(good_rows):
    """A field over the csv module's size limit is reported on its own line, not the last good one."""
    rows = [",".join(mon.CSV_COLUMNS)] + [f"{i / 10},50,6,2e4,1,2" for i in range(good_rows)]
    rows.append("9," + "7" * (csv.field_size_limit() + 10) + ",6,2e4,1,2")
    with pytest.raises(mon.CsvError, match="field larger than field limit") as exc:
        mon.read_csv("\n".join(rows) + "\n")
    assert exc.value.line == good_rows + 2
    assert f"line {good_rows + 2}" in str(exc.value)


def test_csv_file_too_large_empty_and_too_short():
    text = _log(200).to_csv()
    with pytest.raises(mon.CsvError, match="file too large") as exc:
        mon.read_csv(text, max_bytes=1000)
    assert "1000 bytes" in str(exc.value)
    assert mon.read_csv(text, max_bytes=len(text)).size == 200
    with pytest.raises(mon.CsvError, match="too many rows"):
        mon.read_csv(text, max_rows=100)
    with pytest.raises(mon.CsvError, match="empty file") as exc:
        mon.read_csv("")
    assert exc.value.line == 1
    with pytest.raises(mon.CsvError, match="at least 2 data rows"):
        mon.read_csv(",".join(mon.CSV_COLUMNS) + "\n0,1,2,3,4,5\n")
    with pytest.raises(mon.CsvError, match="UTF-8"):
        mon.read_csv(b"\xff\xfe\x00")


def test_torque_log_validation_names_the_field():
    with pytest.raises(ValueError, match=r"t\[2\]: sample times must be strictly increasing"):
        _log(t=np.array([0.0, 1.0, 1.0] + list(range(2, 49))))
    with pytest.raises(ValueError, match=r"pressure\[3\]"):
        _log(pressure=np.array([1.0, 1.0, 1.0, -1.0] + [1.0] * 46))
    with pytest.raises(ValueError, match="pad_speed: expected 50 samples"):
        _log(pad_speed=np.ones(10))


def test_input_errors_are_parameter_errors_with_their_path():
    with pytest.raises(ParameterError) as exc:
        _log(pressure=np.array([1.0, 1.0, 1.0, -1.0] + [1.0] * 46))
    err = exc.value
    assert (err.path, err.value, err.allowed) == ("pressure[3]", -1.0, "a finite number >= 0")
    assert str(err) == f"pressure[3]: {err.message}" == "pressure[3]: got -1.0; allowed: a finite number >= 0"
    with pytest.raises(ParameterError) as exc:
        mon.synthesize(P0, duration=5.0, events=[mon.ConditionerFault(1.0, "wobble")])
    assert exc.value.path == "events[0].mode" and exc.value.value == "wobble"
    with pytest.raises(ParameterError) as exc:
        mon.analyze(_log(), P0, settings="fast")
    assert exc.value.path == "settings"
    # a CSV error is the ParameterError of the input "csv" and keeps its line and column
    with pytest.raises(mon.CsvError) as exc:
        mon.read_csv(",".join(mon.CSV_COLUMNS) + "\n0,50,6,2e4,1,2\n0.1,50,6,-2e4,1,2\n")
    err = exc.value
    assert isinstance(err, ParameterError) and err.path == "csv" and err.allowed == ">= 0"
    assert str(err) == "csv line 3, column 'pressure_Pa': negative value -20000.0; allowed: >= 0"
    again = pickle.loads(pickle.dumps(err))
    assert type(again) is mon.CsvError and str(again) == str(err)
    assert (again.line, again.column, again.reason, again.allowed) == (3, "pressure_Pa", err.reason, ">= 0")


# --------------------------------------------------------------------------- settings
def test_settings_validate_each_field_by_name():
    with pytest.raises(ValueError, match=r"settings.memory: got -1.*\[0.05, 100000\]"):
        mon.MonitorSettings(memory=-1.0)
    with pytest.raises(ValueError, match="settings.harmonics: expected an integer"):
        mon.MonitorSettings(harmonics=2.5)
    with pytest.raises(ValueError, match="settings.bogus: unknown setting"):
        mon.MonitorSettings.from_dict({"bogus": 1})
    s = mon.MonitorSettings.from_dict({"step_threshold": 80.0})
    assert s.step_threshold == 80.0 and mon.MonitorSettings.from_dict(s.to_dict()) == s


def test_analyze_rejects_a_tool_without_rollers():
    with pytest.raises(ValueError, match="tool.kind: got 'rotary'"):
        mon.analyze(_log(), Params.from_dict({"tool": {"kind": "rotary"}}))


# --------------------------------------------------------------------------- the regression model
def test_band_terms_sum_to_the_simulation_conditioning_factors():
    # the per-cycle band terms (constant settings: periodic path; recipe: general path) add up to the
    # lambda_r, lambda_s of cmpmodel.simulate, eqs. (19)-(22)
    for recipe in (None, RECIPE):
        sim = simulate(P0, duration=40.0, dt=0.01, recipe=recipe)
        log = mon.TorqueLog(t=sim.t, roller_torque=sim.roller_torque, pressure=sim.pressure,
                            pad_speed=sim.pad_speed, carrier_speed=sim.carrier_speed)
        model = mon._build_model(log, P0, mon.MonitorSettings())
        np.testing.assert_allclose(model.lam_full[0], sim.lambda_r, atol=1e-13)
        np.testing.assert_allclose(model.lam_full[1], sim.lambda_s, atol=1e-13)
        # rows are beta^k times the band fractions: the k = 0 row is the band laid t_d ago
        k0 = model.band_time[0] >= 0
        d = conditioning.disk_position(model.band_time[0, k0], P0)[1]
        a_s, a_r = conditioning.band_areas(d, P0.conditioner.disk_radius, P0.wafer.radius)
        np.testing.assert_allclose(model.band_unsigned[0, k0], a_r / (math.pi * P0.wafer.radius**2),
                                   atol=1e-14)


def test_regressors_reproduce_the_exact_steady_torques():
    # M_r = r p [c0 E_r + c1 pi R^2 v_p] + Stribeck part (eqs. 11-14) at c0 = mu_c/theta, c1 = sigma2
    p = Params.from_dict({"process": {"pad_speed": 0.01, "carrier_speed": 0.05},
                          "conditioner": {"enabled": False}})  # slow pad: the Stribeck part matters
    log = _log(pad_speed=np.full(50, 0.01), carrier_speed=np.full(50, 0.05))
    model = mon._build_model(log, p, mon.MonitorSettings())
    st = torque.steady_torques(p.updated({"process": {"pressure": 2e4}}))
    f = p.friction
    mr = f.mu_c / f.theta * model.PHI[0, 0] + f.sigma2 * model.PHI[0, 1] + model.known[0]
    ms = f.mu_c / f.theta * model.PHI[1, 0] + f.sigma2 * model.PHI[1, 1] + model.known[1]
    np.testing.assert_allclose(mr, st.roller_torque, rtol=1e-12)
    np.testing.assert_allclose(ms, st.spindle_torque, rtol=1e-12)
    assert abs(model.known[0, 0]) > 1e-3 * st.roller_torque  # the Stribeck part is not negligible here


def test_faulted_conditioning_factors_age_out_or_freeze():
    model = mon._build_model(_log(6000), P0, mon.MonitorSettings())
    tau = 20.0
    t = np.arange(6000) * 0.01
    lift = np.empty(t.size)
    stall = np.empty(t.size)
    bands.faulted_factors(model.band_time, model.band_unsigned, model.beta_pow, model.lam_full[0], tau, 0.0,
                       kt.DETAIL_LIFT_OFF, 0, lift)
    st_s, st_r = bands.stall_area(tau, model.geom)
    bands.faulted_factors(model.band_time, model.band_unsigned, model.beta_pow, model.lam_full[0], tau, st_r,
                       kt.DETAIL_STALL, 0, stall)
    before = t < tau
    np.testing.assert_array_equal(lift[before], model.lam_full[0][before])
    np.testing.assert_array_equal(stall[before], model.lam_full[0][before])
    late = t > tau + (P0.cycles + 1) * P0.belt_period
    assert np.all(lift[late] == 0.0)  # every band laid before the lift-off has aged out
    # a stalled disk keeps conditioning the band where it stopped: sum_k beta^k A_r(y_c(tau)) / (pi R^2)
    y_stop = conditioning.disk_position(tau, P0)[1]
    a_r = conditioning.band_areas(y_stop, P0.conditioner.disk_radius, P0.wafer.radius)[1]
    expected = a_r / (math.pi * P0.wafer.radius**2) * sum(0.5**k for k in range(P0.cycles + 1))
    np.testing.assert_allclose(stall[late], expected, rtol=1e-12)


# --------------------------------------------------------------------------- kernels: jitted vs plain Python
def test_dense_kernels_agree_with_numpy_and_with_plain_python():
    rng = np.random.default_rng(1)
    B = rng.normal(size=(4, 4))
    A = B @ B.T + 4 * np.eye(4)
    b = rng.normal(size=4)
    for chol in (linalg.cholesky, linalg.cholesky.py_func):
        L = np.zeros((4, 4))
        assert chol(A, 4, L)
        np.testing.assert_allclose(L, np.linalg.cholesky(A), rtol=1e-13)
    tmp, x = np.empty(4), np.empty(4)
    linalg.forward(L, 4, b, tmp)
    linalg.backward(L, 4, tmp, x)
    np.testing.assert_allclose(x, np.linalg.solve(A, b), rtol=1e-12)


def test_rls_update_matches_batch_regularized_least_squares_jitted_and_python():
    # theta_t = argmin sum_k lam^(t-k) (y_k - phi_k' theta)^2 + (theta - theta0)' R0 (theta - theta0)
    rng = np.random.default_rng(2)
    n = 40
    phi = rng.normal(size=(n, rls.NREG))
    phi[:, rls.R_RATE] = 0.0
    y = phi @ np.array([0.3, 0.01, 0.2, 0.0]) + 0.1 * rng.normal(size=n)
    prior = np.array([[0.35, 0.005, 0.0, 0.0], [1.0, 4e4, 16.0, 400.0]])
    lam = 0.97
    for update in (rls.rls_update, rls.rls_update.py_func):
        Rd, R2, bd, acc = np.zeros((4, 4)), np.zeros((4, 4)), np.zeros(4), np.zeros(2)
        th, L, work, v1, v2 = prior[0].copy(), np.zeros((4, 4)), np.zeros((4, 4)), np.zeros(4), np.zeros(4)
        rls.rls_solve(Rd, bd, prior, L, th, work, v1, v2)
        for i in range(n):
            update(Rd, bd, R2, acc, th, L, prior, phi[i], y[i], 1.0 if i == 0 else lam, 0.0, work, v1, v2)
        w = lam ** np.arange(n - 1, -1, -1)
        R0 = np.diag(prior[1])
        batch = np.linalg.solve(phi.T @ (w[:, None] * phi) + R0, phi.T @ (w * y) + R0 @ prior[0])
        np.testing.assert_allclose(th, batch, rtol=1e-9, atol=1e-12)


def test_rls_rate_term_tracks_a_ramp_without_lag():
    # with the c0-rate regressor, an exactly linear c0(t) is followed with no lag (the local line fit)
    t = np.arange(0.0, 30.0, 0.01)
    phi = np.zeros((2, 4, t.size))
    phi[0, 0] = 146.0
    phi[0, 3] = 1.0
    c0 = 0.4 - 0.002 * t
    y = c0 * 146.0
    prior = np.array([[0.35, 0.0, 0.0, 0.0], [1.0, 1e6, 16.0, 400.0]])
    th, sd, sg = np.zeros((4, t.size)), np.zeros((4, t.size)), np.zeros(t.size)
    rls.rls_run(t, y, phi, 0, 0.0, prior, 5.0, th, sd, sg)
    late = t > 10
    np.testing.assert_allclose(th[0, late], c0[late], atol=1e-6)
    np.testing.assert_allclose(th[3, late], -0.002, rtol=1e-4)


def test_periodic_amplitude_reads_the_conditioning_coefficient_of_a_synthetic_signal():
    # q = c_d m(t) + quadratic trend: the amplitude against m is c_d exactly (phase-free, detrended);
    # with noise it scatters about c_d
    t = np.arange(0.0, 60.0, 0.01)
    m = 7.0 * conditioning.conditioning_factors(t, P0)[1] * 20.0
    trend = 40.0 - 0.02 * t + 1e-4 * t**2
    out = np.empty(t.size)
    no_blank = np.zeros(t.size, dtype=bool)
    late = t > 10
    for fn in (sdft.periodic_amplitude, sdft.periodic_amplitude.py_func):
        fn(t, 0.05 * m + trend, m, 7.0, 7.0, 3, 0.0, no_blank, out)
        ok = late & np.isfinite(out)
        assert ok.sum() > 0.8 * late.sum()
        np.testing.assert_allclose(out[ok], 0.05, rtol=1e-9)
    q = 0.05 * m + trend + 0.3 * np.random.default_rng(3).normal(size=t.size)
    sdft.periodic_amplitude(t, q, m, 7.0, 7.0, 3, 0.3**2, no_blank, out)
    assert abs(np.nanmean(out[late]) / 0.05 - 1) < 0.02 and np.nanstd(out[late]) < 0.003
    blank = no_blank.copy()
    blank[3000] = True  # a recipe change: its level step is not a periodic component
    sdft.periodic_amplitude(t, q, m, 7.0, 7.0, 3, 0.0, blank, out)
    assert np.all(np.isnan(out[3000:3699])) and np.isfinite(out[3700])


def test_stall_area_is_the_band_area_where_the_disk_stopped():
    model = mon._build_model(_log(), P0, mon.MonitorSettings())
    for tau in (0.3, 3.5, 9.9):
        y = conditioning.disk_position(tau, P0)[1]
        a_s, a_r = conditioning.band_areas(y, P0.conditioner.disk_radius, P0.wafer.radius)
        got = bands.stall_area(tau, model.geom)
        np.testing.assert_allclose(got, (a_s / (math.pi * 0.0225), a_r / (math.pi * 0.0225)), rtol=1e-13)


# --------------------------------------------------------------------------- estimates against the truth
def test_noise_free_run_is_estimated_exactly():
    run = mon.synthesize(P0, duration=60.0, sensor=mon.SensorModel(noise_std=0.0))
    r = mon.analyze(run.log, P0)
    late = r.t > 5
    np.testing.assert_allclose(r.roller.c0[late], P0.friction.mu_c / P0.friction.theta, atol=1e-6)
    np.testing.assert_allclose(r.spindle.c0[late], P0.friction.mu_c / P0.friction.theta, atol=1e-5)
    np.testing.assert_allclose(r.roller.conditioning[late], P0.conditioner.delta_mu / P0.friction.theta,
                               rtol=1e-4)
    np.testing.assert_allclose(r.roller.model, run.truth["roller_torque"], atol=1e-6)
    assert r.events == []


def test_c0_within_tolerance_at_half_a_newton_metre_and_band_covers_the_truth():
    # stated tolerance: |c0 - mu_c/theta| < 0.003 (roller) and < 0.03 (spindle) after 10 s at 0.5 N·m
    # noise; the 95 % band holds the truth most of the time (measured ~90 %: it is slightly optimistic)
    cover = []
    for seed in range(6):
        run = mon.synthesize(P0, duration=90.0, seed=seed)
        r = mon.analyze(run.log, P0)
        k = r.t > 10
        truth = run.truth["c0"][k]
        assert np.max(np.abs(r.roller.c0[k] - truth)) < 0.003
        assert np.max(np.abs(r.spindle.c0[k] - truth)) < 0.03
        cover.append(np.mean((r.roller.c0_lower[k] <= truth) & (truth <= r.roller.c0_upper[k])))
        assert 0.45 < np.median(r.roller.noise_std[k]) < 0.55
    assert 0.8 < np.mean(cover) <= 1.0


def test_recipe_with_idle_step_identifies_offset_and_viscous_slope():
    # an idle step (no pressure) shows the idle torque; pad-speed changes separate c1 = sigma2 from c0
    truth = Params.from_dict({"friction": {"sigma2": 0.012}})
    run = mon.synthesize(truth, recipe=RECIPE, sensor=mon.SensorModel(noise_std=0.2, offset=1.5), seed=4)
    prior = Params()  # the analysis starts from sigma2 = 0.005 and offset 0
    r = mon.analyze(run.log, prior, mon.MonitorSettings(memory=20.0, prior_offset_std=5.0, prior_c1_std=0.05))
    end = r.t > r.t[-1] - 5
    assert np.all(np.abs(r.roller.offset[end] - 1.5) < 0.15)
    assert np.all(np.abs(r.roller.c1[end] - 0.012) < 0.002)
    assert np.all(np.abs(r.roller.c0[end] - 0.35) < 0.003)


def test_pattern_factor_appears_in_c0_and_is_tracked():
    # on a patterned wafer the torques carry f = lambda_p^(n-1) (eq. 34); in a constant recipe the viscous
    # part cannot be told from c0, so the estimate reads f mu_c/theta + (f - 1) sigma2 phi_1/phi_0
    p = Params.from_dict({"pattern": {"enabled": True}})
    run = mon.synthesize(p, duration=220.0, seed=5)
    r = mon.analyze(run.log, p)
    f = run.truth["torque_factor"]
    E_s, E_r = mon.e_integrals(p.process.pad_speed, p.process.carrier_speed, p.wafer.radius)
    ratio = math.pi * p.wafer.radius**2 * p.process.pad_speed / E_r  # phi_1 / phi_0
    seen = run.truth["c0"] + (f - 1) * p.friction.sigma2 * ratio
    k = r.t > 5
    err = np.abs(r.roller.c0[k] - seen[k])
    assert np.sqrt(np.mean(err**2)) < 0.015  # tracking through the transition (memory 5 s)
    assert np.max(err[r.t[k] < 35]) < 0.004  # before the pad touches the trench oxide: lambda_p = 2
    assert np.max(err[r.t[k] > 200]) < 0.004  # planarized


def test_estimates_are_causal_a_truncated_log_gives_the_same_past():
    # alarm times and estimates use data up to then: cutting the log does not change what came before
    run = mon.synthesize(P0, duration=80.0, seed=6, events=[mon.FrictionStep(30.0, 0.02),
                                                            mon.ConditionerFault(50.0, "stall")])
    full = mon.analyze(run.log, P0)
    cut = 6000
    part = dataclasses.replace(run.log, **{k: getattr(run.log, k)[:cut] for k in (
        "t", "roller_torque", "spindle_torque", "pressure", "pad_speed", "carrier_speed")},
        conditioner_on=None)
    short = mon.analyze(part, P0)
    np.testing.assert_allclose(short.roller.c0, full.roller.c0[:cut], rtol=0, atol=1e-12)
    np.testing.assert_allclose(short.statistics["step_llr"], full.statistics["step_llr"][:cut], atol=1e-9)
    before_cut = [e.as_dict() for e in full.events if e.time_s < run.log.t[cut]]
    assert [e.as_dict() for e in short.events] == before_cut
    assert [e.kind for e in full.events] == ["friction_step", "conditioner_fault"]


def test_spectrum_peak_and_parseval():
    t = np.arange(0.0, 120.0, 0.01)
    x = 50.0 + 2.0 * np.sin(2 * np.pi * t / 7.0)
    log = mon.TorqueLog(t=t, roller_torque=x, pressure=np.full(t.size, 2e4), pad_speed=np.ones(t.size),
                        carrier_speed=np.ones(t.size))
    spec = mon.roller_spectrum(log, sweep_period=7.0, max_frequency=50.0)
    f, psd = spec["frequency"], spec["psd"]
    assert abs(f[np.argmax(psd)] - 1 / 7.0) <= (f[1] - f[0])
    # the power of the sinusoid, A^2 / 2 = 2, integrated over the peak (Hann leakage spans a few bins)
    assert abs(np.sum(psd) * (f[1] - f[0]) - 2.0) < 0.1
    assert spec["harmonics"][0] == pytest.approx(1 / 7.0)


# --------------------------------------------------------------------------- static multi-condition fit
def _steady_points(truth, conds, noise, rng):
    """The exact steady torques at each condition with noise added."""
    mr, ms = steady_torques_at(truth, conds)
    return mr + rng.normal(0, noise, len(conds)), ms + rng.normal(0, noise, len(conds))


def test_steady_fit_recovers_the_friction_parameters_and_names_theta_and_mu_c():
    truth = Params.from_dict({"friction": {"mu_c": 0.3, "mu_s": 0.45, "stribeck_velocity": 0.02,
                                           "sigma2": 0.008}, "conditioner": {"enabled": False}})
    # slow pad speeds put sliding speeds near v_s on the wafer, so the Stribeck curve is seen
    conds = [(p, v, w) for p in (1e4, 3e4) for v in (0.005, 0.02, 0.05, 0.3, 1.0, 2.0) for w in (0.5, 2.0)]
    P = np.array(conds)
    mr, ms = _steady_points(truth, conds, 0.05, np.random.default_rng(7))
    fit = mon.fit_steady(P[:, 0], P[:, 1], P[:, 2], mr, ms, params=Params.from_dict(
        {"conditioner": {"enabled": False}}), roller_std=0.05, spindle_std=0.05)
    for k in ("mu_c", "mu_s", "stribeck_velocity", "sigma2"):
        lo, hi = fit.ci[k]
        assert lo <= getattr(truth.friction, k) <= hi, k
    assert fit.held == ("theta",) and fit.std["theta"] is None and fit.ci["theta"] is None
    assert any(w.startswith("theta, mu_c, mu_s: not separately identifiable") for w in fit.warnings)
    # the null direction is the exact symmetry (mu_c, mu_s, theta) -> a (mu_c, mu_s, theta), in log units
    d = fit.null_directions[0]
    v = np.array([d["mu_c"], d["mu_s"], d["stribeck_velocity"], d["sigma2"], d["theta"]])
    np.testing.assert_allclose(np.abs(v), [3**-0.5, 3**-0.5, 0, 0, 3**-0.5], atol=1e-4)
    c = fit.combinations["mu_c/theta"]
    assert c["ci"][0] <= 0.3 <= c["ci"][1] and c["std"] < 0.002


def test_steady_fit_at_fast_pad_speeds_cannot_see_the_stribeck_curve():
    truth = Params.from_dict({"friction": {"mu_c": 0.3, "sigma2": 0.008}, "conditioner": {"enabled": False}})
    conds = [(p, v, w) for p in (1e4, 2e4, 3e4) for v in (0.5, 1.0, 2.0) for w in (1.0, 3.0)]
    P = np.array(conds)
    mr, _ = _steady_points(truth, conds, 0.05, np.random.default_rng(8))
    fit = mon.fit_steady(P[:, 0], P[:, 1], P[:, 2], mr, params=Params.from_dict(
        {"conditioner": {"enabled": False}}), roller_std=0.05)
    assert set(fit.held) == {"theta", "stribeck_velocity", "mu_s"}
    assert any("stribeck_velocity" in w and "Stribeck velocity" in w for w in fit.warnings)
    assert fit.ci["mu_c"][0] <= 0.3 <= fit.ci["mu_c"][1]
    assert fit.ci["sigma2"][0] <= 0.008 <= fit.ci["sigma2"][1]


def test_steady_fit_validation():
    with pytest.raises(ValueError, match="fit: got 'alpha'"):
        mon.fit_steady([1e4], [1.0], [1.0], [10.0], fit=("alpha",))
    with pytest.raises(ValueError, match=r"pressure\[0\]"):
        mon.fit_steady([-1.0], [1.0], [1.0], [10.0])


# --------------------------------------------------------------------------- synthesis
def test_synthesized_truth_and_sensor_effects():
    sensor = mon.SensorModel(noise_std=0.0, offset=0.7, drift_rate=0.01, quantization=0.05)
    run = mon.synthesize(P0, duration=20.0, sensor=sensor, events=[mon.FrictionStep(10.0, 0.03)])
    sim = simulate(P0, duration=20.0, dt=0.01)
    before = run.log.t < 10.0
    expected = np.round((sim.roller_torque + 0.7 + 0.01 * sim.t) / 0.05) * 0.05
    np.testing.assert_allclose(run.log.roller_torque[before], expected[before], atol=1e-9)
    assert np.all(run.truth["mu_c"][~before] == pytest.approx(0.38))
    stepped = simulate(P0.updated({"friction": {"mu_c": 0.38, "mu_s": 0.43}}), duration=20.0, dt=0.01)
    np.testing.assert_allclose(run.truth["roller_torque"][~before], stepped.roller_torque[~before],
                               rtol=1e-12)
    assert [e.kind for e in run.events] == ["friction_step"] and run.events[0].time_s == 10.0
    # same seed, same noise
    a = mon.synthesize(P0, duration=5.0, seed=3).log.roller_torque
    b = mon.synthesize(P0, duration=5.0, seed=3).log.roller_torque
    np.testing.assert_array_equal(a, b)


def test_synthesized_sti_endpoint_is_the_planarization_time():
    p = Params.from_dict({"pattern": {"enabled": True}})
    run = mon.synthesize(p, duration=250.0, sensor=mon.SensorModel(noise_std=0.0))
    (ev,) = [e for e in run.events if e.kind == "sti_endpoint"]
    assert abs(ev.time_s - pattern.planarization_time(p)) <= 0.01
    np.testing.assert_allclose(run.truth["torque_factor"], pattern.torque_factor(run.log.t, p), rtol=1e-12)


def test_synthesis_validation():
    with pytest.raises(ValueError, match="events\\[0\\].mode: got 'wobble'"):
        mon.synthesize(P0, duration=5.0, events=[mon.ConditionerFault(1.0, "wobble")])
    with pytest.raises(ValueError, match="only one conditioner fault"):
        mon.synthesize(P0, duration=5.0, events=[mon.ConditionerFault(1.0), mon.ConditionerFault(2.0)])
    with pytest.raises(ValueError, match="sensor.noise_std"):
        mon.SensorModel(noise_std=-1.0)
    with pytest.raises(ValueError, match="conditioner.enabled"):
        mon.synthesize(Params.from_dict({"conditioner": {"enabled": False}}), duration=5.0,
                       events=[mon.ConditionerFault(1.0)])


def test_steady_points_of_a_recipe_log_feed_the_fit():
    # three loaded recipe steps: mu_c/theta and sigma2 are recovered from the log itself; the mean
    # conditioning torque of each step is a known extra term
    truth = Params.from_dict({"friction": {"sigma2": 0.012}})
    run = mon.synthesize(truth, recipe=RECIPE, seed=13)
    pts = mon.steady_points(run.log, P0)
    assert pts["pressure"].tolist() == [20684.0, 27579.0, 13789.0]  # the idle step gives no point
    assert np.all(pts["extra_roller"] > 0) and np.all(pts["t_start"] >= [7.0, 47.0, 87.0])
    fit = mon.fit_steady(pts["pressure"], pts["pad_speed"], pts["carrier_speed"], pts["roller_torque"],
                         pts["spindle_torque"], roller_std=pts["roller_std"], spindle_std=pts["spindle_std"],
                         extra_roller=pts["extra_roller"], extra_spindle=pts["extra_spindle"])
    assert fit.ci["mu_c"][0] <= 0.35 <= fit.ci["mu_c"][1]
    assert fit.ci["sigma2"][0] <= 0.012 <= fit.ci["sigma2"][1]
    assert "theta" in fit.held and "stribeck_velocity" in fit.held


def test_monitor_kernel_jitted_and_plain_python_agree():
    # the whole estimator and detector pass, with a friction-step alarm and its re-processing
    run = mon.synthesize(P0, duration=25.0, seed=14, events=[mon.FrictionStep(15.0, 0.02)])
    log = run.log
    settings = mon.MonitorSettings()
    model = mon._build_model(log, P0, settings)
    cfg = mon._config(log.t, P0, settings, model)
    n = log.size
    plain = plain_python("monitor")
    # the driver and every kernel it calls, down to the scans, run uncompiled in the copy
    assert hasattr(kernel._run, "py_func") and not hasattr(plain._run, "py_func")
    assert not hasattr(plain.decide_step.__globals__["step_scan"], "py_func")
    assert kernel.decide_step is not plain.decide_step and hasattr(kernel.decide_step, "py_func")
    outputs = []
    for kernels in (kernel, plain):
        est, stats, events = mon._outputs(n)
        nev = kernels.monitor_run(log.t, model.Y, model.PHI.copy(), model.PRIOR, model.kappa0, model.cond,
                                  model.geom, model.recipe_idx, cfg, est, stats, events)
        outputs.append((nev, est, stats, events))
    (n_jit, est_jit, stats_jit, ev_jit), (n_py, est_py, stats_py, ev_py) = outputs
    assert n_jit == n_py == 1 and ev_jit.kind[0] == kt.EV_FRICTION_STEP
    np.testing.assert_allclose(est_jit.theta, est_py.theta, rtol=1e-9, atol=1e-12)  # estimates
    for name in kt.MonitorStatistics._fields:
        np.testing.assert_allclose(getattr(stats_jit, name), getattr(stats_py, name), rtol=1e-7, atol=1e-9)
    np.testing.assert_array_equal(ev_jit.time[:1], ev_py.time[:1])  # alarm time
    np.testing.assert_array_equal(ev_jit.onset[:1], ev_py.onset[:1])  # onset


# --------------------------------------------------------------------------- Sommerfeld lubrication mode
P_SOMM = Params.from_dict({"friction": {"lubrication": "sommerfeld"}})


def test_sommerfeld_regressors_reproduce_the_exact_steady_torques_at_every_pressure():
    # M = c0 phi_0 + c1 phi_1 + Stribeck part at c0 = mu_c/theta and c1 = sigma2(p_0) = k_h eta/(p_0 delta):
    # the viscous stress k_h eta |v_r|/delta does not depend on the load, so phi_1 carries p_0, not p
    p = P_SOMM.updated({"conditioner": {"enabled": False}})
    f = p.friction
    pressures = np.repeat([2e4, 4e4, 1e4, 0.0, 3e4], 10)
    log = _log(pressure=pressures)
    model = mon._build_model(log, p, mon.MonitorSettings())
    p0 = p.process.pressure
    c1 = f.hydrodynamic_factor * f.slurry_viscosity / (p0 * f.film_thickness)
    assert model.PRIOR[0, 0, 1] == pytest.approx(c1, rel=1e-12)  # the prior of c1
    mr = f.mu_c / f.theta * model.PHI[0, 0] + c1 * model.PHI[0, 1] + model.known[0]
    ms = f.mu_c / f.theta * model.PHI[1, 0] + c1 * model.PHI[1, 1] + model.known[1]
    for j in range(0, pressures.size, 10):
        st = torque.steady_torques(p.updated({"process": {"pressure": pressures[j], "pad_speed": 1.0,
                                                          "carrier_speed": 2.0}}))
        assert mr[j] == pytest.approx(st.roller_torque, rel=1e-12, abs=1e-12)
        assert ms[j] == pytest.approx(st.spindle_torque, rel=1e-12, abs=1e-12)
    loaded = pressures > 0
    assert np.ptp(model.PHI[0, 1][loaded]) == 0.0 and np.all(model.PHI[0, 1][~loaded] == 0.0)
    # the Stribeck part is the mixed-regime excess (g(So) - mu_c)/theta: large, and it grows with p
    assert model.known[0, 10] > model.known[0, 0] > 0.01 * mr[0]
    # the velocity mode keeps phi_1 proportional to p and c1 = sigma2
    vel = mon._build_model(log, P0.updated({"conditioner": {"enabled": False}}), mon.MonitorSettings())
    np.testing.assert_allclose(vel.PHI[0, 1], P0.tool.roller_radius * pressures * math.pi * 0.15**2 * 1.0,
                               rtol=1e-12)
    assert vel.PRIOR[0, 0, 1] == P0.friction.sigma2


def test_sommerfeld_mode_friction_step_is_found_and_c0_tracked():
    # constant recipe in the mixed regime; the step shifts the whole Stribeck curve by 0.02 (mu_c and mu_s)
    run = mon.synthesize(P_SOMM, duration=70.0, seed=21, events=[mon.FrictionStep(35.0, 0.02)])
    r = mon.analyze(run.log, P_SOMM)
    assert [e.kind for e in r.events] == ["friction_step"]
    ev = r.events[0]
    assert 0.0 <= ev.time_s - 35.0 <= 10.0 and abs(ev.onset_s - 35.0) <= 0.05
    assert ev.value == pytest.approx(0.02 / P_SOMM.friction.theta, abs=0.005)
    truth = run.truth["c0"]
    k = (r.t > 10) & ((r.t < 35.0) | (r.t > ev.time_s + 1.0))
    assert np.max(np.abs(r.roller.c0[k] - truth[k])) < 0.003
    assert np.max(np.abs(r.roller.c0[r.t > 60] - (0.35 + 0.02))) < 0.003
    # without the Sommerfeld law in the model, c0 reads the mixed-regime excess as Coulomb friction
    wrong = mon.analyze(run.log, P0)
    assert np.median(np.abs(wrong.roller.c0[r.t > 60] - 0.37)) > 0.005


def test_steady_fit_in_the_sommerfeld_mode_fits_so_s_and_k_h():
    # noise-free steady points at several pressures and speeds: the Sommerfeld parameters come back
    truth = P_SOMM.updated({"friction": {"stribeck_sommerfeld": 2.0e-3, "hydrodynamic_factor": 2.0},
                            "conditioner": {"enabled": False}})
    P = np.array([(p, v, w) for p in (7e3, 2e4, 5e4) for v, w in ((0.6, 2.0), (1.5, 4.0))])
    mr, ms = mon._steady_model(truth, {}, P[:, 0], P[:, 1], P[:, 2])
    start = P_SOMM.updated({"conditioner": {"enabled": False}})
    fit = mon.fit_steady(P[:, 0], P[:, 1], P[:, 2], mr, ms, params=start)
    assert fit.fitted == ("mu_c", "mu_s", "stribeck_sommerfeld", "hydrodynamic_factor")
    assert fit.held == ("theta",)
    assert fit.estimates["stribeck_sommerfeld"] == pytest.approx(2.0e-3, rel=1e-5)
    assert fit.estimates["hydrodynamic_factor"] == pytest.approx(2.0, rel=1e-5)
    assert fit.combinations["mu_c/theta"]["value"] == pytest.approx(0.35, rel=1e-6)
    with pytest.raises(ValueError, match="sommerfeld lubrication mode"):
        mon.fit_steady(P[:, 0], P[:, 1], P[:, 2], mr, params=start, fit=("sigma2",))
