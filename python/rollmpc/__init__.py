"""rollmpc — predictive roll-over prevention after Jalali et al. (2018).

Rust core (``rollmpc._core``): prediction model, discretisation, condensed QP and its clarabel
solve, and the roll-angle estimator. Conventions: ISO 8855 axes, SI units, wheel order fl, fr, rl, rr (docs/theory.md §1).
"""
from ._core import (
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
from .params import EstimatorTuning, MpcTuning, VehicleParams
from .plant import Plant
from .plant_params import PlantParams
from .plants import PlantLike, PlantSpec
from .report import RunResult
from .sensors import SensorParams
# the closed loop; the module stays importable as rollmpc.simulate's own path
from .simulate import simulate  # noqa: E402

from ._core import __version__  # the workspace Cargo.toml's version, the one place it is set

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
