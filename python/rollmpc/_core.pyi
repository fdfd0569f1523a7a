"""Type stubs of the Rust extension ``rollmpc._core`` (crates/rollmpc-py)."""
from typing import Any, Sequence

import numpy as np
import numpy.typing as npt

Arr = npt.NDArray[np.float64]

GRAVITY: float

class ParameterError(ValueError):
    """A vehicle or tuning parameter is out of range (message names the field and value)."""

class InputError(ValueError):
    """A run-time input (state, torque, time step) is not usable."""

class SolverSetupError(RuntimeError):
    """The QP solver could not be built."""

def vehicle_preset(name: str) -> dict[str, float]: ...
def mpc_tuning_preset(name: str) -> dict[str, float | int]: ...
def validate_vehicle(vehicle: Any) -> None: ...
def validate_mpc_tuning(tuning: Any) -> None: ...
def continuous_model(vehicle: Any, u: float, v: float, yaw_rate: float, steer: float) -> tuple[Arr, Arr, Arr, Arr]: ...
def prediction_model(vehicle: Any, u: float, v: float, yaw_rate: float, steer: float, ts: float) -> tuple[Arr, Arr, Arr]: ...
def initial_state(vehicle: Any, u: float, v: float, yaw_rate: float, roll: float, roll_rate: float, steer: float) -> Arr: ...
def condensed_qp(
    vehicle: Any,
    tuning: Any,
    u: float,
    x0: Sequence[float] | Arr,
    steer: float,
    driver_torque: Sequence[float] | Arr,
    previous_move: Sequence[float] | Arr,
    brake_torque: Sequence[float] | Arr | None = None,
) -> tuple[Arr, Arr, Arr, Arr, Arr, Arr]: ...

class MpcOutput:
    @property
    def torque_adjustment(self) -> Arr: ...
    @property
    def torque(self) -> Arr: ...
    @property
    def slack(self) -> float: ...
    @property
    def ri_predicted(self) -> Arr: ...
    @property
    def status(self) -> str: ...
    @property
    def iterations(self) -> int: ...
    @property
    def solve_time_s(self) -> float: ...

class RolloverMpc:
    def __init__(self, vehicle: Any, tuning: Any) -> None: ...
    def step(
        self,
        u: float,
        v: float,
        yaw_rate: float,
        roll: float,
        roll_rate: float,
        steer: float,
        driver_torque: Sequence[float] | Arr,
        brake_torque: Sequence[float] | Arr | None = None,
    ) -> MpcOutput: ...
    def reset(self) -> None: ...
    @property
    def vehicle(self) -> Any: ...
    @property
    def tuning(self) -> Any: ...
