"""Sensitivity of model outputs to the parameters: local elasticities and global Sobol' indices.

:func:`local_sensitivity` gives the elasticities d ln y / d ln x of scalar
outputs (:data:`cmpmodel.outputs.OUTPUTS`) at one operating point by central
differences; :func:`sobol` gives the first-order and total Sobol' indices of
the outputs over ranges of the parameters, with bootstrap confidence
intervals, using SALib (Sobol' sequence sampling after Saltelli, and the
Saltelli/Jansen estimators). docs/MODEL.md §7 states the definitions and choices.

References
----------
.. [1] A. Saltelli et al., "Variance based sensitivity analysis of model output. Design and
   estimator for the total sensitivity index," Comput. Phys. Commun. 181(2), pp. 259-270, 2010.
   doi:10.1016/j.cpc.2009.09.018
.. [2] J. Herman and W. Usher, "SALib: An open-source Python library for sensitivity analysis,"
   J. Open Source Softw. 2(9), 97, 2017. doi:10.21105/joss.00097
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .errors import ParameterError
from .params import Params, ParamSpec
from .reads import parameters_read
from .sweeps import check_params, parameter_spec, resolve_outputs, run_chunks, values_builder

#: relative step of the central differences of :func:`local_sensitivity`
RELATIVE_STEP = 1e-3
#: elasticities smaller than this in magnitude are below what the differences resolve (the exact
#: torques' quadrature error, about 1e-10 relative, over 2 h is 5e-8): :func:`local_sensitivity`
#: reports them as 0, so a parameter without effect does not show as a bar of rounding noise
RESOLUTION = 1e-6
#: an output costing more than this per evaluation [s] is taken to read every parameter (see _traced)
TRACE_COST = 1e-2


def _span(spec: ParamSpec) -> float:
    """Width of the slider range of ``spec``, or of its allowed range without a slider [SI]."""
    if spec.slider_min is not None and spec.slider_max is not None:
        return spec.slider_max - spec.slider_min
    return spec.maximum - spec.minimum


def _default_parameters(params: Params) -> list[ParamSpec]:
    """The float parameters that apply to the tool kind and have a value (not null)."""
    from .sweeps import numeric_parameters
    return [s for s in numeric_parameters(params.tool.kind)
            if s.type == "float" and getattr(getattr(params, s.group), s.key) is not None]


def _traced(output) -> bool:
    """Whether :func:`local_sensitivity` traces the parameters ``output`` reads: not a steady output (it
    reads every parameter, through the exact torques' cache) nor one costing more than
    :data:`TRACE_COST` (the dynamic start-up, cached on its parameters too): tracing those would cost
    an evaluation and spare none."""
    return output.steady is None and output.cost <= TRACE_COST


def _float_spec(path: str, params: Params) -> ParamSpec:
    spec = parameter_spec(path, params.tool.kind)
    if spec.type != "float":
        raise ParameterError(path, "an integer parameter has no derivative; give a real-valued parameter",
                             value=path, allowed="a float parameter")
    if getattr(getattr(params, spec.group), spec.key) is None:
        raise ParameterError(path, f"is null ({spec.null_meaning}); set a value to study its sensitivity",
                             value=None, allowed=spec.range_text())
    return spec


def _specs(params: Params, parameters) -> list[ParamSpec]:
    if parameters is None:
        return _default_parameters(params)
    names = [parameters] if isinstance(parameters, str) else list(parameters)
    if not names:
        raise ParameterError("parameters", "give at least one parameter", value=parameters)
    return [_float_spec(n, params) for n in dict.fromkeys(names)]


# --------------------------------------------------------------------------- local
@dataclass(frozen=True)
class LocalSensitivity:
    """Local sensitivities of outputs to parameters at one operating point.

    Attributes
    ----------
    outputs, parameters : tuple of str
        Row and column labels of :attr:`values`.
    values : ndarray, shape (len(outputs), len(parameters))
        Elasticity d ln y / d ln x [-] where the parameter value is not 0;
        where it is 0, the range-scaled derivative (dy/dx) span / y [-]: the
        relative change of y over the parameter's slider range, linearized.
        0 where its magnitude is below :data:`RESOLUTION` (1e-6, rounding noise of the
        differences) and where the output does not read the parameter; NaN where y = 0
        or y is undefined.
    kinds : tuple of str
        Per parameter: ``"elasticity"`` or ``"range"`` (the range-scaled form).
    output_values : dict
        The outputs at the operating point [SI].
    parameter_values : dict
        The parameter values [SI].
    spans : dict
        The span used by the range-scaled form, per parameter [SI].
    step : float
        The relative step of the differences.
    unread : dict
        Per output, the parameters it does not read at this point (:mod:`cmpmodel.reads`): their
        elasticity is 0 exactly, and a parameter no output reads was not evaluated.
    evaluations : int
        Number of model runs (1 + 2 per parameter some output reads).
    """

    outputs: tuple[str, ...]
    parameters: tuple[str, ...]
    values: np.ndarray
    kinds: tuple[str, ...]
    output_values: dict[str, float]
    parameter_values: dict[str, float]
    spans: dict[str, float]
    step: float = RELATIVE_STEP
    unread: dict[str, tuple[str, ...]] = field(default_factory=dict)
    evaluations: int = 0

    def __getitem__(self, key: tuple[str, str]) -> float:
        """``result[output, parameter]``."""
        out, par = key
        return float(self.values[self.outputs.index(out), self.parameters.index(par)])

    def as_dict(self) -> dict[str, Any]:
        return {"outputs": list(self.outputs), "parameters": list(self.parameters),
                "values": [[None if not math.isfinite(x) else float(x) for x in row] for row in self.values],
                "kinds": list(self.kinds), "output_values": _json(self.output_values),
                "parameter_values": dict(self.parameter_values), "spans": dict(self.spans), "step": self.step,
                "unread": {k: list(v) for k, v in self.unread.items()}, "evaluations": self.evaluations}


def _json(d: Mapping[str, float]) -> dict[str, float | None]:
    return {k: (float(v) if math.isfinite(v) else None) for k, v in d.items()}


def local_sensitivity(params: Params, outputs=("spindle_torque",), parameters: Sequence[str] | None = None,
                      *, step: float = RELATIVE_STEP, engine=None) -> LocalSensitivity:
    """Elasticities d ln y / d ln x of ``outputs`` at ``params``, by central differences.

    Parameters
    ----------
    params : Params
        Operating point.
    outputs : str or sequence of str
        Names in :data:`cmpmodel.outputs.OUTPUTS` that apply to the tool kind.
    parameters : sequence of str, optional
        ``"group.key"`` of real-valued parameters; default every float parameter
        that applies to the tool kind and is not null.
    step : float
        Relative step h (default 1e-3): x(1 ± h). The exact torques carry a
        quadrature error of about 1e-10 relative, which a difference divides by
        2h (about 5e-8 here), while the truncation error of the central
        difference is of order h^2 (1e-6 times the curvature in ln x): h = 1e-3
        balances the two. A step that would leave the allowed range is taken
        one-sided. At x = 0 the step is h times the parameter's slider span,
        forward.

        A parameter that an output does not read at ``params`` (traced by
        :func:`cmpmodel.reads.parameters_read`) cannot move it: its elasticity
        is 0 exactly, and a parameter that no output reads is not evaluated.
    engine : Engine, dask.distributed.Client or str, optional
        Where the evaluations run (as for :func:`cmpmodel.sweep`).

    Returns
    -------
    LocalSensitivity
    """
    params = check_params(params)
    outs = resolve_outputs(outputs, params.tool.kind)
    specs = _specs(params, parameters)
    if not (isinstance(step, (int, float)) and 0 < step <= 0.1):
        raise ParameterError("step", f"got {step!r}; allowed: a number in (0, 0.1]", value=step,
                             allowed="(0, 0.1]")
    keys = tuple(s.path for s in specs)
    x0 = [float(getattr(getattr(params, s.group), s.key)) for s in specs]
    # a parameter an output does not read at this point cannot move it: its elasticity is 0 exactly,
    # and a parameter no output reads needs no evaluations (cmpmodel.reads)
    everything = frozenset(keys)
    reads = {o.name: parameters_read(o.function, params)[1] if _traced(o) else everything for o in outs}
    moved = {j for j, k in enumerate(keys) if any(k in r for r in reads.values())}
    settings = [tuple(x0)]
    plan = {}  # per parameter moved: (index of its lower setting, hi - lo, scale)
    kinds = []
    for j, (s, x) in enumerate(zip(specs, x0)):
        span = _span(s)
        kinds.append("elasticity" if x != 0 else "range")
        if j not in moved:
            continue
        dx = step * abs(x) if x != 0 else step * span
        lo, hi = x - dx, x + dx
        lo_ok = lo > s.minimum or (lo == s.minimum and not s.exclusive_minimum)
        hi_ok = hi <= s.maximum
        if not lo_ok:
            lo = x
        if not hi_ok:
            hi = x
        plan[j] = (len(settings), hi - lo, x if x != 0 else span)
        for v in (lo, hi):
            row = list(x0)
            row[j] = v
            settings.append(tuple(row))
    build = values_builder(params, keys)
    values = run_chunks(build, settings, outs, engine, None)
    table = np.full((len(outs), len(specs)), np.nan)
    for i, o in enumerate(outs):
        y = values[o.name]
        y0 = y[0]
        if y0 == 0 or not math.isfinite(y0):
            continue
        for j, k in enumerate(keys):
            if k not in reads[o.name]:
                table[i, j] = 0.0
                continue
            at, width, scale = plan[j]
            if width > 0:
                # d ln y / d ln x = (dy/dx) x / y, or (dy/dx) span / y at x = 0
                e = (y[at + 1] - y[at]) / width * scale / y0
                table[i, j] = 0.0 if abs(e) < RESOLUTION else e
    unread = {o.name: tuple(k for k in keys if k not in reads[o.name]) for o in outs}
    return LocalSensitivity(outputs=tuple(o.name for o in outs), parameters=keys, values=table,
                            kinds=tuple(kinds), unread=unread, evaluations=len(settings),
                            output_values={o.name: float(values[o.name][0]) for o in outs},
                            parameter_values=dict(zip(keys, x0)),
                            spans={s.path: _span(s) for s in specs}, step=step)


# --------------------------------------------------------------------------- global (Sobol')
@dataclass(frozen=True)
class SobolResult:
    """First-order and total Sobol' indices with bootstrap confidence intervals.

    Attributes
    ----------
    outputs, parameters : tuple of str
        Row and column labels of the index arrays.
    S1, S1_conf, ST, ST_conf : ndarray, shape (len(outputs), len(parameters))
        First-order indices, total indices [-] and the half-widths of their
        confidence intervals at ``conf_level`` (bootstrap over the samples).
    ranges : dict
        ``parameter -> (low, high)`` sampled [SI].
    log_scale : dict
        ``parameter -> True`` where the range was sampled uniformly in ln x.
    samples : int
        N, the base sample size; the model ran N (d + 2) times.
    evaluations : int
        Number of model runs.
    seed : int
        Seed of the scrambled Sobol' sequence and of the bootstrap.
    conf_level : float
        Confidence level of the intervals.
    """

    outputs: tuple[str, ...]
    parameters: tuple[str, ...]
    S1: np.ndarray
    S1_conf: np.ndarray
    ST: np.ndarray
    ST_conf: np.ndarray
    ranges: dict[str, tuple[float, float]]
    log_scale: dict[str, bool]
    samples: int
    evaluations: int
    seed: int
    conf_level: float = 0.95
    output_mean: dict[str, float] = field(default_factory=dict)
    output_std: dict[str, float] = field(default_factory=dict)

    def as_dict(self) -> dict[str, Any]:
        def rows(a):
            return [[None if not math.isfinite(x) else float(x) for x in r] for r in a]
        return {"outputs": list(self.outputs), "parameters": list(self.parameters),
                "S1": rows(self.S1), "S1_conf": rows(self.S1_conf), "ST": rows(self.ST),
                "ST_conf": rows(self.ST_conf), "ranges": {k: list(v) for k, v in self.ranges.items()},
                "log_scale": dict(self.log_scale), "samples": self.samples, "evaluations": self.evaluations,
                "seed": self.seed, "conf_level": self.conf_level, "output_mean": _json(self.output_mean),
                "output_std": _json(self.output_std)}


def _check_samples(samples) -> int:
    if isinstance(samples, bool) or not isinstance(samples, (int, np.integer)) or samples < 2 \
            or samples & (samples - 1) or samples > 2**20:
        raise ParameterError("samples", f"got {samples!r}; allowed: a power of 2 from 2 to 1048576 "
                             "(the Sobol' sequence is balanced only at powers of 2)",
                             value=samples, allowed="a power of 2 in [2, 1048576]")
    return int(samples)


def _ranges(params: Params, specs: list[ParamSpec], ranges) -> tuple[list[tuple[float, float]], list[bool]]:
    given = dict(ranges or {})
    paths = {s.path for s in specs}
    for k in given:
        if k not in paths:
            raise ParameterError(f"ranges.{k}", "not among the parameters studied: "
                                 f"{', '.join(sorted(paths))}", value=k, allowed=", ".join(sorted(paths)))
    bounds, logs = [], []
    for s in specs:
        if s.path in given:
            r = given[s.path]
            if isinstance(r, (str, bytes)) or not isinstance(r, (Sequence, np.ndarray)) or len(r) != 2:
                raise ParameterError(s.path, "expected a range [low, high] in SI", value=r,
                                     allowed=s.range_text())
            lo, hi = s.validate(r[0]), s.validate(r[1])
        elif s.slider_min is not None and s.slider_max is not None:
            lo, hi = s.slider_min, s.slider_max
        else:
            lo, hi = s.minimum, s.maximum
        if not lo < hi:
            raise ParameterError(s.path, f"the range [{lo:g}, {hi:g}] is empty; give low < high",
                                 value=[lo, hi], allowed=s.range_text())
        bounds.append((float(lo), float(hi)))
        logs.append(s.scale == "log" and lo > 0)
    return bounds, logs


def sobol(params: Params | None, outputs=("spindle_torque",), parameters: Sequence[str] | None = None,
          ranges: Mapping[str, Sequence[float]] | None = None, samples: int = 1024, seed: int = 0,
          engine=None, *, model: Callable[[np.ndarray], np.ndarray] | None = None,
          num_resamples: int = 100, conf_level: float = 0.95) -> SobolResult:
    """Global Sobol' sensitivity indices S1 and ST of ``outputs`` over parameter ranges.

    Samples N (d + 2) points of a scrambled Sobol' sequence (SALib's
    ``sample.sobol`` with ``calc_second_order=False``, Saltelli's design),
    evaluates the outputs there and estimates the indices with SALib's
    ``analyze.sobol`` (Saltelli 2010 first-order, Jansen total estimators),
    with bootstrap confidence intervals.

    Parameters
    ----------
    params : Params or None
        Base operating point (the parameters not studied keep their values).
        None only with ``model``.
    outputs : str or sequence of str
        Output names (registry names; with ``model``, labels of its columns).
    parameters : sequence of str, optional
        ``"group.key"`` of real-valued parameters; default every float parameter
        that applies to the tool kind and is not null. With ``model``: labels of
        the input columns (required).
    ranges : mapping, optional
        ``parameter -> (low, high)`` [SI], validated against the parameter's range;
        default the slider range (the allowed range where there is no slider).
        Parameters with a log-scale slider are sampled uniformly in ln x.
        Required with ``model``.
    samples : int
        Base sample size N, a power of 2 (default 1024).
    seed : int
        Seed (>= 0) of the sequence's scrambling and of the bootstrap (which uses
        seed + 1): equal seeds give equal results.
    engine : Engine, dask.distributed.Client or str, optional
        Where the model evaluations run (as for :func:`cmpmodel.sweep`); the
        indices are identical for equal seeds.
    model : callable, optional
        Hook replacing the model: ``model(X) -> Y`` with X of shape (n, d) in the
        order of ``parameters`` and Y of shape (n,) or (n, len(outputs)).
    num_resamples : int
        Bootstrap resamples (default 100).
    conf_level : float
        Confidence level of the intervals (default 0.95).

    Returns
    -------
    SobolResult
    """
    from SALib.analyze import sobol as _analyze  # imported here: SALib loads pandas and matplotlib
    from SALib.sample import sobol as _sample

    n_base = _check_samples(samples)
    if not isinstance(seed, (int, np.integer)) or isinstance(seed, bool) or seed < 0:
        raise ParameterError("seed", f"got {seed!r}; allowed: an integer >= 0", value=seed,
                             allowed="an integer >= 0")
    if model is None:
        params = check_params(params)
        outs = resolve_outputs(outputs, params.tool.kind)
        out_names = tuple(o.name for o in outs)
        specs = _specs(params, parameters)
        names = tuple(s.path for s in specs)
        bounds, logs = _ranges(params, specs, ranges)
    else:
        out_names = (outputs,) if isinstance(outputs, str) else tuple(outputs)
        names = tuple(parameters or ())
        if not names or not ranges or set(ranges) != set(names):
            raise ParameterError("ranges", "a model hook needs its parameters and a range for each",
                                 value=ranges, allowed="ranges for every parameter")
        bounds = [tuple(float(x) for x in ranges[n]) for n in names]
        logs = [False] * len(names)
    d = len(names)
    sampled = [[math.log(lo), math.log(hi)] if lg else [lo, hi] for (lo, hi), lg in zip(bounds, logs)]
    problem = {"num_vars": d, "names": list(names), "bounds": sampled}
    X = _sample.sample(problem, n_base, calc_second_order=False, seed=int(seed))
    for j, lg in enumerate(logs):
        if lg:
            X[:, j] = np.exp(X[:, j])
    for j, (lo, hi) in enumerate(bounds):  # exp(ln x) may round past an end of the range
        X[:, j] = np.clip(X[:, j], lo, hi)
    if model is None:
        build = values_builder(params, names)
        rows = [tuple(r) for r in X.tolist()]
        values = run_chunks(build, rows, outs, engine, None)
        Y = np.column_stack([values[n] for n in out_names])
    else:
        Y = np.asarray(model(X), dtype=float).reshape(X.shape[0], -1)
        if Y.shape[1] != len(out_names):
            raise ParameterError("outputs", f"the model returned {Y.shape[1]} columns for "
                                 f"{len(out_names)} outputs", value=Y.shape[1])
    shape = (len(out_names), d)
    S1, S1c, ST, STc = (np.full(shape, np.nan) for _ in range(4))
    for i in range(len(out_names)):
        y = Y[:, i]
        if not np.all(np.isfinite(y)) or np.ptp(y) == 0:
            continue  # undefined somewhere, or constant: no variance to apportion
        res = _analyze.analyze(problem, y, calc_second_order=False, num_resamples=num_resamples,
                               conf_level=conf_level, seed=int(seed) + 1)  # SALib reads seed 0 as none
        S1[i], S1c[i], ST[i], STc[i] = res["S1"], res["S1_conf"], res["ST"], res["ST_conf"]
    return SobolResult(outputs=out_names, parameters=names, S1=S1, S1_conf=S1c, ST=ST, ST_conf=STc,
                       ranges=dict(zip(names, bounds)), log_scale=dict(zip(names, logs)), samples=n_base,
                       evaluations=int(X.shape[0]), seed=int(seed), conf_level=conf_level,
                       output_mean={n: float(np.mean(Y[:, i])) for i, n in enumerate(out_names)},
                       output_std={n: float(np.std(Y[:, i])) for i, n in enumerate(out_names)})
