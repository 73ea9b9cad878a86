"""``POST /api/conditioning``: conditioner trajectories, band areas, factors and coverage (Section IV)."""

from __future__ import annotations

import time
from typing import Annotated, Literal

import numpy as np
from fastapi import APIRouter, Query
from pydantic import BaseModel

from cmpmodel import conditioned_region, conditioning, coverage
from cmpmodel.outputs import units_of

from ...schemas import ConditioningRequest
from ..deps import model_errors, params_from
from ..errors import InputError, error_item
from ..limits import AppLimits, Limits
from ..responses import SI_CSV, CsvQuery, FastJSONResponse, FormatQuery, csv_response

router = APIRouter(prefix="/conditioning", tags=["conditioning"])

UNITS = units_of("t", "xi", "y", "x", "band_offset", "band_area_signed", "band_area_unsigned", "lambda_s",
                "lambda_r", "moment_spindle", "moment_roller", "exact_moment_spindle", "exact_moment_roller",
                "half_range", "belt_length", "belt_period", "sweep_period", "cycles", "dwell")


class Path2D(BaseModel):
    xi: list[float]
    y: list[float]


class ConditioningResult(BaseModel):
    t: list[float]
    trajectory: dict[str, Path2D]
    disk_position: dict[str, list[float]]
    band_offset: list[float | None]
    band_area_signed: list[float | None]
    band_area_unsigned: list[float | None]
    lambda_s: list[float]
    lambda_r: list[float]
    moment_spindle: list[float]
    moment_roller: list[float]
    exact_moment_spindle: list[float] | None
    exact_moment_roller: list[float] | None
    coverage: dict | None
    notes: list[str]
    half_range: float
    cycles: int
    belt_period: float | None
    belt_length: float
    sweep_period: float
    kind: str
    units: dict[str, str]


def exact_moments_within(t: np.ndarray, params, budget: float) -> tuple[np.ndarray, np.ndarray]:
    """:func:`conditioned_region.exact_conditioning_moments` in growing chunks of samples, stopped with a
    422 once it has run ``budget`` seconds or is on course to take more than twice that."""
    out_s, out_r = np.empty(t.size), np.empty(t.size)
    # the first sample outside the clock: it pays the kernels' compilation when they are not warm yet
    out_s[:1], out_r[:1] = conditioning.exact_conditioning_moments(t[:1], params)
    t0 = time.perf_counter()
    done, chunk = 1, 8
    while done < t.size:
        stop = min(done + chunk, t.size)
        out_s[done:stop], out_r[done:stop] = \
            conditioned_region.exact_conditioning_moments(t[done:stop], params)
        done = stop
        elapsed = time.perf_counter() - t0
        projected = elapsed * t.size / done
        if done < t.size and (elapsed > budget or (elapsed > 0.25 * budget and projected > 2 * budget)):
            raise InputError([error_item(
                ["window", "exact"], f"window.exact: the exact conditioned-region torques of "
                f"{t.size:,} samples would take about {projected:.0f} s at these settings, more than the "
                f"limit of {budget:g} s (server setting max_exact_seconds); set window.exact to false, "
                f"use fewer window.points, or fewer belt cycles (conditioner.cycles)", True,
                f"false, or fewer samples: about {max(1, int(done * budget / elapsed)):,} fit in the limit")])
        per_sample = elapsed / done
        chunk = max(1, min(2 * chunk, int((budget - elapsed) / per_sample) if per_sample > 0 else 2 * chunk))
    return out_s, out_r


def _check_coverage(params, w, limit: float) -> None:
    def work(sweeps: int) -> float:
        return coverage.coverage_work(params, n_sweeps=sweeps, n_xi=w.coverage_xi, n_y=w.coverage_y)

    needed = work(w.coverage_sweeps)
    if needed > limit:
        lo, hi = 0, w.coverage_sweeps  # the most sweeps that fit (the work grows with the sweeps)
        while hi - lo > 1:
            mid = (lo + hi) // 2
            lo, hi = (mid, hi) if work(mid) <= limit else (lo, mid)
        fits = f"at most {lo:,} sweeps on this grid" if lo >= 1 else \
            "a coarser grid (not even one sweep fits on this one)"
        raise InputError([error_item(
            ["window", "coverage_sweeps"], f"window.coverage_sweeps: a coverage map of "
            f"{w.coverage_sweeps:,} sweeps on a {w.coverage_xi} x {w.coverage_y} grid needs about "
            f"{needed:.3g} steps at these settings, more than the limit of {limit:.3g} (server setting "
            f"max_coverage_work); use fewer sweeps, a coarser grid, or set window.coverage to false",
            w.coverage_sweeps, fits)])


def compute(body: ConditioningRequest, limits: Limits):
    """The conditioning payload of ``body`` within ``limits`` (coverage-map work, exact-torque time)."""
    params = params_from(body)
    c, w = params.conditioner, body.window
    duration = w.duration if w.duration is not None else 2.0 * c.sweep_period  # two sweeps, Figs. 9, 11
    t = np.linspace(0.0, duration, w.points)
    notes: list[str] = []
    out: dict = {"t": t}
    with model_errors(body):
        out["trajectory"] = {}
        for kind in conditioning.KINDS:  # Fig. 9(a): both mechanisms on an infinitely long pad
            xi, y = conditioning.pad_trajectory(t, params, kind=kind)
            out["trajectory"][kind] = {"xi": xi, "y": y}
        xi, y = conditioning.pad_trajectory(t, params, belt=True)  # Fig. 9(b)
        out["trajectory"]["belt"] = {"xi": xi, "y": y}
        x_c, y_c = conditioning.disk_position(t, params)
        out["disk_position"] = {"x": x_c, "y": y_c}
        d = conditioning.band_offset(t, params)
        exists = np.isfinite(d)
        signed = np.full(t.size, np.nan)
        unsigned = np.full(t.size, np.nan)
        if exists.any():
            signed[exists], unsigned[exists] = conditioning.band_areas(d[exists], c.disk_radius,
                                                                       params.wafer.radius)
        out.update(band_offset=d, band_area_signed=signed, band_area_unsigned=unsigned)
        out["lambda_s"], out["lambda_r"] = conditioning.conditioning_factors(t, params)
        out["moment_spindle"], out["moment_roller"] = conditioning.conditioning_moments(t, params)
        out["exact_moment_spindle"] = out["exact_moment_roller"] = None
        out["coverage"] = None
        if params.process.pad_speed > 0:
            if w.coverage:  # refused before the (cheaper to check) exact torques are computed
                _check_coverage(params, w, limits.max_coverage_work)
            if w.exact:
                out["exact_moment_spindle"], out["exact_moment_roller"] = \
                    exact_moments_within(t, params, limits.max_exact_seconds)
            if w.coverage:
                cov = coverage.coverage_map(params, n_sweeps=w.coverage_sweeps, n_xi=w.coverage_xi,
                                            n_y=w.coverage_y)
                out["coverage"] = {"xi": cov.xi, "y": cov.y, "dwell": cov.dwell, "duration": cov.duration,
                                   "lap_ratio": cov.lap_ratio, "mean_dwell": cov.mean_dwell,
                                   "uniformity_cv": cov.uniformity_cv,
                                   "uncovered_fraction": cov.uncovered_fraction,
                                   "min_to_mean": cov.min_to_mean}
        else:
            notes.append("pad at rest: no exact conditioned-region torques and no coverage map "
                         "(both follow pad points along the belt)")
    out.update(notes=notes, half_range=params.half_range, cycles=params.cycles,
               belt_period=params.belt_period, belt_length=params.tool.belt_length,
               sweep_period=c.sweep_period, kind=c.kind, units=UNITS)
    return out


@router.post("", response_model=ConditioningResult, summary="Conditioner kinematics and conditioning factors")
def conditioning_series(limits: AppLimits, body: ConditioningRequest | None = None, fmt: FormatQuery = "json",
                        part: Annotated[Literal["series", "coverage"],
                                        Query(description="CSV only: the time series or the coverage map")]
                        = "series", csv_opts: CsvQuery = SI_CSV):
    """Over ``window.duration`` (default two sweeps, 2 T_c): the disk-center trajectories on an
    infinite pad for both mechanisms and on the belt (Fig. 9, eqs. 15-17), the band under the wafer
    and its signed/unsigned areas (eqs. 18, 21), the factors lambda_s, lambda_r (eqs. 19-20,
    Fig. 11), the extra torques dM lambda (eqs. 19, 22) and, beyond the paper, the exact extra
    torques over the true conditioned region; and the coverage map of the belt (footnote 8)."""
    out = compute(body or ConditioningRequest(), limits)
    if fmt == "csv":
        if part == "coverage":
            cov = out["coverage"]
            if cov is None:
                return csv_response({"xi": [], "y": [], "dwell": []}, UNITS, "coverage.csv", csv_opts)
            XI, Y = np.meshgrid(cov["xi"], cov["y"])
            return csv_response({"xi": XI.ravel(), "y": Y.ravel(), "dwell": cov["dwell"].ravel()}, UNITS,
                                "coverage.csv", csv_opts)
        tr = out["trajectory"]
        cols = {"t": out["t"]}
        for kind in (*conditioning.KINDS, "belt"):
            cols[f"xi_{kind}"] = tr[kind]["xi"]
            cols[f"y_{kind}"] = tr[kind]["y"]
        for k in ("band_offset", "band_area_signed", "band_area_unsigned", "lambda_s", "lambda_r",
                  "moment_spindle", "moment_roller", "exact_moment_spindle", "exact_moment_roller"):
            if out[k] is not None:
                cols[k] = out[k]
        units = {**UNITS, **{k: UNITS[k.split("_", 1)[0]] for k in cols if k.startswith(("xi_", "y_"))}}
        return csv_response(cols, units, "conditioning.csv", csv_opts)
    return FastJSONResponse(out)
