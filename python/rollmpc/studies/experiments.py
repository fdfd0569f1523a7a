"""The paper's experiments as functions (docs/theory.md §8–§9): SISM, the fishhook and its NHTSA sweep,
the double lane change and the flick, with the settings of the paper for each."""
from __future__ import annotations

from dataclasses import dataclass

from rollmpc.studies.maneuvers import DEG, KMH, MPH, DoubleLaneChange, Fishhook, Flick, Sism, sism_swa_at
from rollmpc.params import EXP_HCG, SIM_HCG, EstimatorTuning, MpcTuning  # noqa: F401 (SIM_HCG, EXP_HCG: ex.* names)
from rollmpc.plants.ours.params import PlantParams
from rollmpc.loop.result import RunResult
from rollmpc.loop.sensors import SensorParams
from rollmpc.loop.simulate import simulate



@dataclass
class SismResult:
    left: RunResult
    right: RunResult
    swa_left: float     # rad
    swa_right: float    # rad

    @property
    def swa(self) -> float:
        return 0.5 * (self.swa_left + self.swa_right)

    def key_figures(self) -> dict:
        return {"swa_03g_left_deg": self.swa_left / DEG, "swa_03g_right_deg": self.swa_right / DEG,
                "swa_03g_deg": self.swa / DEG, "swa_fishhook_deg": 6.5 * self.swa / DEG}


def _check_speed(name: str, value, hi: float, unit: str) -> None:
    """An entry speed in [1, hi] in the argument's own unit, else a ValueError naming it."""
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not 1.0 <= value <= hi:
        raise ValueError(f"{name} must be in [1, {hi:g}] {unit}, got {value!r}")


def sensing(sensors, estimator: EstimatorTuning, vehicle=None) -> dict:
    """simulate()'s sensor_params and estimator_tuning for a sensor preset name (perfect, rt,
    consumer) or a SensorParams: the estimator told where the accelerometer is mounted and given
    the blend's steady weight from the sensors' error budget (``EstimatorTuning.for_sensors``),
    for ``vehicle`` (default: the paper's Equinox). ``perfect`` keeps the paper's tuning as it
    is (the paper's comparisons)."""
    sp = sensors if isinstance(sensors, SensorParams) else SensorParams.preset(sensors)
    if sp.name == "perfect":
        return {"sensor_params": sp, "estimator_tuning": estimator}
    from rollmpc.params import VehicleParams
    return {"sensor_params": sp, "estimator_tuning": estimator.for_sensors(vehicle or VehicleParams.paper_equinox(), sp)}


def _files(params: dict | None, plant, mpc: MpcTuning, est: EstimatorTuning, sensors, sim: dict):
    """The plant and simulate()'s keywords with a parameter file's tables (:mod:`rollmpc.files`,
    ``files.load_all``) in place of the experiment's defaults: [plant] the simulated car, [vehicle]
    the controller's model (default: derived from the plant), [mpc], [estimator], [sensors]; the
    caller's further simulate() keywords ``sim`` on top (a ``sensor_params`` among them, given the
    simulate() way, is the installation too: it takes the place of ``sensors``)."""
    sim = dict(sim)
    sensors = sim.pop("sensor_params", sensors)
    params = params or {}
    unknown = set(params) - {"vehicle", "mpc", "estimator", "plant", "sensors"}
    if unknown:
        raise ValueError(f"params: unknown table {sorted(unknown)[0]!r}")
    plant = params.get("plant") or plant
    model = params.get("vehicle")
    # the estimator's error budget with the file's car; without a file the paper's Equinox, as
    # the paper's experiments have always been run
    car = model or (plant.prediction_params() if "plant" in params else None)
    kw = sensing(params.get("sensors") or sensors, params.get("estimator") or est, car)
    kw = dict(controller_model=model, mpc_tuning=params.get("mpc") or mpc, **kw)
    kw.update(sim)
    return plant, kw


def sism(h_cg: float = SIM_HCG, seed: int = 0, params: dict | None = None) -> SismResult:
    """SISM at 50 mph left and right (2 ms step: a slow maneuver); ``params`` as in
    :func:`fishhook` (only its [plant] matters: the controller is off)."""
    pp = (params or {}).get("plant") or PlantParams.paper_equinox(h_cg)
    runs = [simulate(Sism(direction=d), pp, controller=False, dt=0.002, seed=seed) for d in (1, -1)]
    return SismResult(runs[0], runs[1], sism_swa_at(runs[0].handwheel, runs[0].a_y),
                      sism_swa_at(runs[1].handwheel, runs[1].a_y))


def fishhook(speed_mph: float, amplitude: float, direction: int = 1, controller: bool = True,
             h_cg: float = SIM_HCG, seed: int = 0, use_estimate: bool = True,
             plant: PlantParams | None = None, sensors="rt", params: dict | None = None, **sim) -> RunResult:
    """NHTSA fishhook at ``speed_mph`` with handwheel amplitude ``amplitude`` [rad], paper
    simulation tuning (Table 2). ``plant`` replaces the paper's Equinox at ``h_cg``; ``sensors`` a
    preset name or SensorParams (see :func:`sensing`); ``params`` a parameter file's tables
    (``files.load_all``: [plant], [vehicle], [mpc], [estimator], [sensors]) in place of these
    defaults; further keywords (faults, sensor_params, controller_model) go to :func:`simulate`."""
    _check_speed("speed_mph", speed_mph, 124.0, "mph")
    pp, kw = _files(params, plant or PlantParams.paper_equinox(h_cg), MpcTuning.paper_simulation(),
                    EstimatorTuning.paper_simulation(), sensors, sim)
    return simulate(Fishhook(amplitude=amplitude, speed=speed_mph * MPH, direction=direction),
                    pp, controller=controller, seed=seed, use_estimate=use_estimate, **kw)


def double_lane_change(speed_kmh: float = 55.0, controller: bool = True, h_cg: float = EXP_HCG,
                       seed: int = 0, sensors="rt", params: dict | None = None, **sim) -> RunResult:
    """ISO 3888-1 double lane change, experiment tuning (RI_max 0.65); the run carries its course
    and the cones it hit (``run.cone_hits``, ``run.cone_crossings``). ``params`` as in
    :func:`fishhook`; further keywords go to :func:`simulate`."""
    _check_speed("speed_kmh", speed_kmh, 200.0, "km/h")
    pp, kw = _files(params, PlantParams.paper_equinox(h_cg), MpcTuning.paper_double_lane_change(),
                    EstimatorTuning.paper_experiment(), sensors, sim)
    m = DoubleLaneChange(speed=speed_kmh * KMH, steering_ratio=pp.steering_ratio, wheelbase=pp.wheelbase)
    r = simulate(m, pp, controller=controller, seed=seed, **kw)
    r.course = m
    r.cone_crossings = m.cone_crossings(r.x, r.y, r.psi)
    return r


def flick(speed_kmh: float = 45.0, controller: bool = True, h_cg: float = EXP_HCG, seed: int = 0,
          sensors="rt", params: dict | None = None, **sim) -> RunResult:
    """The paper's flick, experiment tuning (RI_max 0.60); ``params`` as in :func:`fishhook`;
    further keywords go to :func:`simulate`."""
    _check_speed("speed_kmh", speed_kmh, 200.0, "km/h")
    pp, kw = _files(params, PlantParams.paper_equinox(h_cg), MpcTuning.paper_flick(),
                    EstimatorTuning.paper_experiment(), sensors, sim)
    return simulate(Flick(speed=speed_kmh * KMH), pp, controller=controller, seed=seed, **kw)
