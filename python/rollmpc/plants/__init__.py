"""The plants the closed loop can drive, behind one small protocol.

A *plant spec* (``PlantSpec``) is the parameter object of a vehicle: it names the controller's
model derived from it and builds the running plant. A *plant* (``PlantLike``) is what
:func:`rollmpc.loop.simulate.simulate` steps. Two implement it:

- our plant, :class:`rollmpc.plants.ours.plant.Plant` built from :class:`rollmpc.plants.ours.params.PlantParams`;
- the CommonRoad multibody model, :class:`rollmpc.plants.commonroad.CommonRoadPlant` built from
  :class:`rollmpc.plants.commonroad.CommonRoadVehicle` (``pip install 'rollmpc[plants]'``).
"""
from __future__ import annotations

from typing import Protocol, runtime_checkable

from rollmpc.params import VehicleParams


@runtime_checkable
class PlantLike(Protocol):
    """A running plant: SI inputs and outputs, fixed-step, deterministic."""

    t: float
    rolled_over: bool

    def set_inputs(self, handwheel: float, torque_cmd=(0.0, 0.0, 0.0, 0.0), brake_torque=(0.0, 0.0, 0.0, 0.0)) -> None: ...
    def set_motor_limits(self, t_min, t_max) -> None: ...
    def step(self) -> None: ...
    def truth(self) -> dict:
        """The state now (SI; the keys of our plant's; ``kappa``, each wheel's longitudinal slip
        fl fr rl rr, is optional: the actuator path's slip control reads it, and a plant without
        it runs without that slip control, as a plant with its own or none)."""

    @property
    def finished(self) -> str | None:
        """Why the run ends now ("rolled_over", "two_inch_lift", "non_finite"), or None."""


@runtime_checkable
class PlantSpec(Protocol):
    """The parameters of a vehicle the loop can build a plant from."""

    name: str
    steering_ratio: float
    t_min: float
    t_max: float

    @property
    def wheelbase(self) -> float: ...
    def prediction_params(self) -> VehicleParams: ...
    def build(self, speed: float, dt: float) -> PlantLike: ...


__all__ = ["PlantLike", "PlantSpec"]
