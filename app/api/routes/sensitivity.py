"""``POST /api/sensitivity``: local elasticities or Sobol' indices of outputs (MODEL.md §7)."""

from __future__ import annotations

import math
from collections.abc import Callable

from fastapi import APIRouter, Request
from pydantic import BaseModel

from cmpmodel import LocalSensitivity, Params, SobolResult, local_sensitivity, sobol
from cmpmodel.engine import Engine

from ...cluster import request_engine
from ...schemas import SensitivityRequest
from ...settings import Settings
from ...whatif_schemas import SensitivityOptions
from ..deps import params_from
from ..errors import InputError, error_item
from ..responses import FastJSONResponse
from ..whatif import (
    DeadlineEngine,
    check_study,
    elasticity_reason,
    output_info,
    parameter_info,
    study_errors,
    units_of_study,
)

router = APIRouter(prefix="/sensitivity", tags=["what-if"])


class SobolIndices(BaseModel):
    S1: float | None
    S1_conf: float | None
    ST: float | None
    ST_conf: float | None


class SensitivityResult(BaseModel):
    method: str
    tool: str
    outputs: list[str]
    parameters: list[str]
    units: dict[str, str]
    parameter_info: dict[str, dict[str, str]]
    output_info: dict[str, dict[str, str]]
    # local
    elasticities: dict[str, dict[str, float | None]] | None = None
    kinds: dict[str, str] | None = None
    reasons: dict[str, dict[str, str]] | None = None
    output_values: dict[str, float | None] | None = None
    parameter_values: dict[str, float] | None = None
    spans: dict[str, float] | None = None
    step: float | None = None
    unread: dict[str, list[str]] | None = None  # per output, the parameters it does not use here (0)
    # sobol
    indices: dict[str, dict[str, SobolIndices]] | None = None
    ranges: dict[str, list[float]] | None = None
    log_scale: dict[str, bool] | None = None
    samples: int | None = None
    evaluations: int | None = None  # model runs (both methods)
    seed: int | None = None
    conf_level: float | None = None
    output_mean: dict[str, float | None] | None = None
    output_std: dict[str, float | None] | None = None


def check_sensitivity(body: SensitivityRequest, limits: Settings) -> Params:
    """The operating point of a sensitivity request, once a Sobol' sample size is within the
    server's ``max_sobol_samples``; a 422 otherwise."""
    params = params_from(body)
    options = body.sensitivity
    if options.method == "sobol" and options.samples > limits.max_sobol_samples:
        raise InputError([error_item(
            ["sensitivity", "samples"], f"sensitivity.samples: {options.samples:,} is more than the server's "
            f"limit of {limits.max_sobol_samples:,} (setting max_sobol_samples, environment variable "
            "CMP_EXPLORER_MAX_SOBOL_SAMPLES)", options.samples,
            f"a power of 2 from 2 to {limits.max_sobol_samples:,}")])
    return params


def compute_sensitivity(params: Params, options: SensitivityOptions, engine: Engine,
                        seconds: float) -> LocalSensitivity | SobolResult:
    """The analysis of ``options`` at ``params`` on ``engine``; its errors as 422s (``seconds``: the
    time limit a :class:`~app.api.whatif.StudyTimeout` names)."""
    with study_errors("sensitivity", options.model_dump(), seconds):
        if options.method == "local":
            return local_sensitivity(params, options.outputs, options.parameters, step=options.step,
                                     engine=engine)
        return sobol(params, options.outputs, options.parameters, options.ranges,
                     samples=options.samples, seed=options.seed, engine=engine)


def sensitivity_payload(params: Params, method: str, result: LocalSensitivity | SobolResult) -> dict:
    """The JSON of ``POST /api/sensitivity`` (:class:`SensitivityResult`) for ``result``."""
    common = {"method": method, "tool": params.tool.kind, "outputs": list(result.outputs),
              "parameters": list(result.parameters),
              "units": units_of_study(result.parameters, result.outputs),
              "parameter_info": parameter_info(result.parameters), "output_info": output_info(result.outputs)}
    if method == "local":
        return {**common, **_local_payload(result)}
    return {**common, **_sobol_payload(result)}


def sensitivity_job(body: SensitivityRequest, limits: Settings) -> Callable[[Engine], dict]:
    """The work of a sensitivity job (``POST /api/jobs``): ``body`` checked now as
    ``POST /api/sensitivity`` checks it (the same 422s), computed later on the job's engine."""
    params = check_sensitivity(body, limits)
    options, seconds = body.sensitivity, limits.max_sweep_seconds
    check_study(lambda engine: compute_sensitivity(params, options, engine, seconds))
    return lambda engine: sensitivity_payload(params, options.method,
                                              compute_sensitivity(params, options, engine, seconds))


@router.post("", response_model=SensitivityResult, response_model_exclude_none=True,
             summary="Local elasticities or Sobol' indices of outputs with respect to parameters")
def run_sensitivity(request: Request, body: SensitivityRequest | None = None):
    """``method: "local"``: the elasticities d ln y / d ln x of each output to each parameter at the
    operating point (central differences, relative step ``step``), with ``kinds`` saying where a
    parameter at 0 gets the range-scaled form instead, and a one-line reading of each value; a
    parameter the model does not use for an output at this setting (``unread``) has elasticity 0
    without being evaluated.
    ``method: "sobol"``: first-order and total Sobol' indices with bootstrap confidence half-widths
    over ``ranges`` (default the slider ranges; log-scale sliders sampled in ln x), from
    N (d + 2) model runs. Parameters default to every real-valued one that applies to the tool
    kind and is not null. Both carry the registry's symbol, description and unit of each parameter.
    ``POST /api/jobs`` runs the same analysis as a job, with progress and cancel."""
    body = body or SensitivityRequest()
    limits = request.app.state.settings
    params = check_sensitivity(body, limits)
    with request_engine(request) as engine:
        deadline = DeadlineEngine(limits.max_sweep_seconds, engine)
        result = compute_sensitivity(params, body.sensitivity, deadline, limits.max_sweep_seconds)
    return FastJSONResponse(sensitivity_payload(params, body.sensitivity.method, result))


def _finite(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


def _local_payload(result) -> dict:
    kinds = dict(zip(result.parameters, result.kinds))
    table = {o: {p: _finite(result.values[i, j]) for j, p in enumerate(result.parameters)}
             for i, o in enumerate(result.outputs)}
    reasons = {o: {p: elasticity_reason(o, p, table[o][p], kinds[p], result.spans[p],
                                        p in result.unread.get(o, ()))
                   for p in result.parameters} for o in result.outputs}
    return {"elasticities": table, "kinds": kinds, "reasons": reasons,
            "output_values": {o: _finite(v) for o, v in result.output_values.items()},
            "parameter_values": dict(result.parameter_values), "spans": dict(result.spans),
            "step": result.step, "unread": {o: list(v) for o, v in result.unread.items()},
            "evaluations": result.evaluations}


def _sobol_payload(result) -> dict:
    indices = {o: {p: {k: _finite(getattr(result, k)[i, j]) for k in ("S1", "S1_conf", "ST", "ST_conf")}
                   for j, p in enumerate(result.parameters)} for i, o in enumerate(result.outputs)}
    return {"indices": indices, "ranges": {k: list(v) for k, v in result.ranges.items()},
            "log_scale": dict(result.log_scale), "samples": result.samples, "evaluations": result.evaluations,
            "seed": result.seed, "conf_level": result.conf_level,
            "output_mean": {k: _finite(v) for k, v in result.output_mean.items()},
            "output_std": {k: _finite(v) for k, v in result.output_std.items()}}
