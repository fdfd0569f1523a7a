"""Monte Carlo robustness of the 50 mph fishhook to model uncertainty (robustness issue).

The plant's parameters are drawn per run — mass ±10 %, sprung C.G. height ±5 cm, roll inertia
±20 %, tyre peak friction 0.8–1.1 (dry asphalt is 1.0), cornering stiffness ±20 %, sensor noise
×2 — while the controller keeps its nominal model (``PlantParams.prediction_params()`` of the
nominal plant). Each draw is run with the controller off and on; a run passes without two-inch
wheel lift. Run i draws from ``numpy.random.default_rng([seed, i])``, so the results do not
depend on how many workers share the runs, or whether they are local processes or a Dask cluster.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from rollmpc.studies import experiments as ex
from rollmpc.studies.monte_defaults import FISHHOOK_AMPLITUDE
from rollmpc.params import SIM_HCG
from rollmpc.plants.ours.params import PlantParams
from rollmpc.pool import dask_map, pool_map
from rollmpc.loop.sensors import SensorParams

NOMINAL_AMPLITUDE = FISHHOOK_AMPLITUDE
NOMINAL_MU = 1.0                        # the calibrated tyre's friction level, "dry asphalt"
NOMINAL_HCG = SIM_HCG                   # m, the Equinox's (the draws' C.G. heights are around it)


@dataclass(frozen=True)
class Draw:
    mass_scale: float
    h_cg: float
    i_xx_scale: float
    friction: float
    stiffness_scale: float
    noise_scale: float

    def plant(self, nominal: PlantParams | None = None) -> PlantParams:
        """This draw's plant around ``nominal`` (default: the paper's Equinox); the C.G. height
        is drawn as an offset from the nominal's 0.747 m and applied to ``nominal``."""
        p = nominal or PlantParams.paper_equinox()
        k = self.friction / NOMINAL_MU
        tyre = p.tyre.with_(mu_y=p.tyre.mu_y * k, mu_x=p.tyre.mu_x * k)
        return p.replace(m=p.m * self.mass_scale, m_s=p.m_s * self.mass_scale, i_z=p.i_z * self.mass_scale,
                         h_cg=self.h_cg if nominal is None else p.h_cg + (self.h_cg - NOMINAL_HCG), i_xx=p.i_xx * self.i_xx_scale, tyre=tyre,
                         lambda_ky_front=p.lambda_ky_front * self.stiffness_scale,
                         lambda_ky_rear=p.lambda_ky_rear * self.stiffness_scale)

    def sensors(self) -> SensorParams:
        s = SensorParams()
        k = self.noise_scale
        return replace(s, accel_noise=s.accel_noise * k, yaw_rate_noise=s.yaw_rate_noise * k,
                       roll_rate_noise=s.roll_rate_noise * k, velocity_noise=s.velocity_noise * k,
                       velocity_rate_noise=s.velocity_rate_noise * k)


def draw(seed: int, i: int) -> Draw:
    rng = np.random.default_rng([seed, i])
    return Draw(mass_scale=rng.uniform(0.9, 1.1), h_cg=NOMINAL_HCG + rng.uniform(-0.05, 0.05),
                i_xx_scale=rng.uniform(0.8, 1.2), friction=rng.uniform(0.8, 1.1),
                stiffness_scale=rng.uniform(0.8, 1.2), noise_scale=2.0)


def run_one(args: tuple) -> dict:
    """One draw, controller off and on: the row of the results table. ``args``: (seed, run,
    amplitude [rad], nominal plant or None, controller's model or None)."""
    seed, i, amplitude, nominal, model = args
    d = draw(seed, i)
    plant = d.plant(nominal)
    model = model or (nominal or PlantParams.paper_equinox()).prediction_params()
    row = {"run": i, **d.__dict__}
    for ctrl in (False, True):
        r = ex.fishhook(50.0, amplitude, 1, ctrl, seed=seed * 100003 + i, plant=plant,
                        sensor_params=d.sensors(), controller_model=model)
        kf = r.key_figures()
        tag = "on" if ctrl else "off"
        row[f"two_inch_lift_{tag}"] = kf["two_inch_lift"]
        row[f"rolled_over_{tag}"] = kf["rolled_over"]
        row[f"peak_abs_ri_{tag}"] = kf["peak_abs_ri_true"]
        row[f"peak_abs_roll_deg_{tag}"] = kf["peak_abs_roll_deg"]
    return row


def wilson(k: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """95 % Wilson score interval of a pass rate k/n."""
    if n == 0:
        return (0.0, 1.0)
    p = k / n
    den = 1 + z * z / n
    c = (p + z * z / (2 * n)) / den
    h = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / den
    return (max(0.0, c - h), min(1.0, c + h))


def run(runs: int, seed: int = 0, workers: int = 1, dask_scheduler: str | None = None,
        amplitude: float = NOMINAL_AMPLITUDE, progress=None, nominal: PlantParams | None = None,
        model=None) -> list[dict]:
    """All rows, in run order, whatever the workers. ``nominal``: the plant the draws vary
    (default the paper's Equinox); ``model``: the controller's VehicleParams (default derived
    from the nominal plant)."""
    jobs = [(seed, i, amplitude, nominal, model) for i in range(runs)]
    rows = dask_map(run_one, jobs, dask_scheduler, progress) if dask_scheduler else pool_map(run_one, jobs, workers, progress)
    return sorted(rows, key=lambda r: r["run"])


def summary(rows: list[dict]) -> dict:
    n = len(rows)
    out = {"runs": n}
    for tag in ("off", "on"):
        k = sum(not r[f"two_inch_lift_{tag}"] for r in rows)
        lo, hi = wilson(k, n)
        out[f"pass_rate_{tag}"] = k / n if n else float("nan")
        out[f"pass_rate_{tag}_ci95"] = [lo, hi]
        out[f"rolled_over_{tag}"] = sum(r[f"rolled_over_{tag}"] for r in rows)
    worst = sorted(rows, key=lambda r: -r["peak_abs_ri_on"] - 10 * r["two_inch_lift_on"])[:3]
    out["worst_controlled"] = worst
    return out
