"""rollmpc — predictive roll-over prevention after Jalali et al. (2018).

Rust core (``rollmpc._core``): prediction model, discretisation, condensed QP and its clarabel
solve, and the roll-angle estimator. Conventions: ISO 8855 axes, SI units, wheel order fl, fr, rl, rr (docs/theory.md §1).
"""
from rollmpc._core import (
    GRAVITY,
    InputError,
    MpcOutput,
    ParameterError,
    RollEstimator,
    RolloverMpc,
    SolverSetupError,
    condensed_qp,
    continuous_model,
    estimator_transition,
    initial_state,
    prediction_model,
    affine_prediction_model,
)
from rollmpc.params import EstimatorTuning, MpcTuning, VehicleParams
from rollmpc.plants.ours.plant import Plant
from rollmpc.plants.ours.params import PlantParams
from rollmpc.plants import PlantLike, PlantSpec
from rollmpc.loop.result import RunResult
from rollmpc.loop.sensors import SensorParams
from rollmpc.loop.simulate import simulate

from rollmpc._core import __version__  # the workspace Cargo.toml's version, the one place it is set

import sys as _sys

from rollmpc._moved import Aliases as _Aliases

# the former flat module paths import as their new places (rollmpc._moved)
if not any(isinstance(f, _Aliases) for f in _sys.meta_path):
    _sys.meta_path.append(_Aliases())
# rollmpc.simulate is the function; its former module path is entered here, so that importing it
# finds the module without rebinding the function's name to it
_sys.modules.setdefault("rollmpc.simulate", _sys.modules["rollmpc.loop.simulate"])

__all__ = [
    "EstimatorTuning",
    "GRAVITY",
    "InputError",
    "MpcOutput",
    "MpcTuning",
    "Plant",
    "PlantLike",
    "PlantParams",
    "PlantSpec",
    "RunResult",
    "SensorParams",
    "simulate",
    "ParameterError",
    "RollEstimator",
    "RolloverMpc",
    "SolverSetupError",
    "VehicleParams",
    "condensed_qp",
    "continuous_model",
    "estimator_transition",
    "initial_state",
    "prediction_model",
    "affine_prediction_model",
]
