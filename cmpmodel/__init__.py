"""cmpmodel: wafer/pad friction in linear chemical mechanical planarization.

A model library after J. Yi, "On the wafer/pad friction of chemical mechanical
planarization (CMP) processes - Part I: Modeling and analysis", IEEE Trans.
Semicond. Manuf. 18(3), 2005. All quantities in SI.

Example::

    import cmpmodel
    p = cmpmodel.Params.from_dict({"process": {"pad_speed": 2.0}})
    cmpmodel.steady_torques(p).roller_torque   # [N·m]
"""

from __future__ import annotations

import importlib

from . import units
from .batch import LogError, analyze_many, summarize
from .conditioned_region import (
    ConditioningMomentComparison,
    compare_conditioning_moments,
    exact_conditioning_moments,
)
from .conditioning import (
    band_areas,
    band_first_moment,
    band_offset,
    conditioning_factors,
    conditioning_moment_scales,
    conditioning_moments,
    disk_position,
    pad_trajectory,
    trajectory_gap,
)
from .coverage import CoverageMap, coverage_map
from .dask_engine import DaskEngine
from .engine import Cancelled, Engine, LocalEngine, ProcessEngine
from .errors import ParameterError
from .friction import DynamicTorques, dynamic_torques, linearize, steady_coefficient, stribeck
from .identification import fit_steady
from .integrals import e_integrals, e_integrals_fast_pad
from .kinematics import relative_speed, relative_velocity, stick_radius
from .monitor import (
    ConditionerFault,
    FrictionStep,
    MonitorSettings,
    SensorModel,
    TorqueLog,
    analyze,
    read_csv,
    synthesize,
    write_csv,
)
from .outputs import OUTPUTS, SERIES_UNITS, Output
from .params import PARAMETERS, Params, ParamSpec, parameter_table
from .pattern import (
    average_pressure,
    contact_fraction,
    contact_time,
    pattern_factor,
    planarization_time,
    step_height,
    torque_factor,
)
from .presets import PRESETS, preset_params
from .sensitivity import LocalSensitivity, SobolResult, local_sensitivity, sobol
from .simulate import RecipeStep, SimulationResult, simulate
from .sweeps import SweepResult, sweep
from .torque import SteadyTorques, approximation_errors, effective_friction, steady_torques

__all__ = [
    "analyze_many", "Cancelled", "DaskEngine", "LogError", "ProcessEngine", "summarize",
    "Engine", "LocalEngine", "LocalSensitivity", "local_sensitivity", "Output", "OUTPUTS", "SERIES_UNITS",
    "sobol", "SobolResult", "sweep", "SweepResult",
    "PARAMETERS", "PRESETS", "analyze", "approximation_errors", "average_pressure", "band_areas",
    "band_first_moment", "band_offset", "compare_conditioning_moments", "ConditionerFault",
    "conditioning_factors", "conditioning_moment_scales", "conditioning_moments",
    "ConditioningMomentComparison", "contact_fraction", "contact_time", "coverage_map", "CoverageMap",
    "disk_position", "dynamic_torques", "DynamicTorques", "e_integrals", "e_integrals_fast_pad",
    "effective_friction", "exact_conditioning_moments", "fit_steady", "FrictionStep", "linearize",
    "MonitorSettings", "pad_trajectory", "ParameterError", "parameter_table", "Params", "ParamSpec",
    "pattern_factor",
    "planarization_time", "preset_params", "read_csv", "RecipeStep", "relative_speed",
    "relative_velocity", "SensorModel", "simulate", "SimulationResult", "steady_coefficient",
    "steady_torques", "SteadyTorques", "step_height", "stick_radius", "stribeck", "synthesize",
    "torque_factor", "TorqueLog", "trajectory_gap", "units", "warmup", "write_csv",
]

#: Modules whose numba kernels :func:`warmup` compiles (each defines ``_warmup()``), in the order a
#: page opening at once needs them: torques and E maps first, the monitor last.
KERNEL_MODULES = ("integrals", "torque", "friction", "conditioning", "conditioned_region", "coverage",
                  "pattern", "simulate", "monitor", "belt")


def warmup(modules=None, on_ready=None) -> list[str]:
    """Compile (or load from the on-disk cache) the numba kernels; returns the modules warmed.

    Parameters
    ----------
    modules : sequence of str, optional
        Names out of :data:`KERNEL_MODULES` (default: all, in that order).
    on_ready : callable, optional
        Called with each module's name once its kernels are ready (also for a
        module without kernels).

    The first call of a kernel otherwise pays its compilation (about half a
    second each); a server calls this once at start-up.
    """
    done = []
    for name in KERNEL_MODULES if modules is None else modules:
        try:
            mod = importlib.import_module(f"{__name__}.{name}")
        except ModuleNotFoundError as exc:
            if exc.name != f"{__name__}.{name}":
                raise
            mod = None  # optional module not present
        fn = getattr(mod, "_warmup", None)
        if fn is not None:
            fn()
            done.append(name)
        if on_ready is not None:
            on_ready(name)
    return done
