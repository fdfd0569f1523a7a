"""The result of one closed-loop run: time series as numpy arrays (SI), the key figures
(docs/theory.md §10), CSV and the run's figure (:mod:`rollmpc.report` draws it)."""
from __future__ import annotations

import csv
import math
from dataclasses import dataclass, fields

import numpy as np

from rollmpc.units import MPH, RAD_TO_DEG, TWO_INCH


# The unit of each time series in the CSV column names: s, m, rad, mps (m/s), radps (rad/s),
# mps2 (m/s²), 1ps (1/s), N, Nm (N·m); "" for a dimensionless one.
UNITS = {
    "t": "s", "handwheel": "rad", "delta": "rad", "u": "mps", "v": "mps", "yaw_rate": "radps", "roll": "rad",
    "roll_rate": "radps", "phi": "rad", "theta": "rad", "roll_est": "rad", "a_x": "mps2", "a_y": "mps2",
    "a_y_meas": "mps2", "ri_true": "", "ri_eq16": "", "ri_predicted": "", "sideslip": "rad", "x": "m", "y": "m",
    "psi": "rad", "slack": "", "est_degraded": "", "gamma2": "", "eta2": "1ps", "fz": "N", "lift": "m", "torque_cmd": "Nm",
    "adjustment": "Nm", "driver_torque": "Nm", "u_meas": "mps", "v_meas": "mps", "u_dot_meas": "mps2",
    "v_dot_meas": "mps2", "yaw_rate_meas": "radps", "roll_rate_meas": "radps", "brake": "Nm",
    "motor": "Nm",
}


@dataclass
class RunResult:
    """One closed-loop run. Time series are sampled every plant step; angles in rad, torques in
    N·m, forces in N, speeds in m/s (SI throughout; the key figures convert at the edge)."""

    maneuver: str
    controller: bool
    speed_entry: float
    rolled_over: bool
    ri_max: float
    t: np.ndarray
    handwheel: np.ndarray
    delta: np.ndarray
    u: np.ndarray
    v: np.ndarray
    yaw_rate: np.ndarray
    roll: np.ndarray
    roll_rate: np.ndarray
    phi: np.ndarray
    theta: np.ndarray
    roll_est: np.ndarray
    a_x: np.ndarray
    a_y: np.ndarray
    a_y_meas: np.ndarray
    ri_true: np.ndarray
    ri_eq16: np.ndarray
    ri_predicted: np.ndarray
    sideslip: np.ndarray
    x: np.ndarray
    y: np.ndarray
    psi: np.ndarray
    slack: np.ndarray
    est_degraded: np.ndarray
    fz: np.ndarray
    lift: np.ndarray
    torque_cmd: np.ndarray
    adjustment: np.ndarray
    driver_torque: np.ndarray
    mpc_t: np.ndarray
    mpc_step_s: np.ndarray
    mpc_iterations: np.ndarray
    mpc_status: np.ndarray
    # the MPC's inputs per step: u, v, yaw_rate, roll, roll_rate, steer, driver torque fl..rr
    mpc_inputs: np.ndarray
    # the plant and why the run ended early ("" when it ran to the end)
    plant: str = "equinox"
    ended: str = ""
    # the estimator's blend weight Γ₂ of eq. 4 [-]
    gamma2: np.ndarray | None = None
    # the estimator's observer gain η₂ each step [1/s] (raised above its tuning where the gate opened)
    eta2: np.ndarray | None = None
    # the sensor preset (SensorParams.name)
    sensors: str = "perfect"
    # what the sensors gave at each plant step (the last sample: IMU rate, GPS/INS rate):
    # u, v [m/s], u̇, v̇ [m/s²] from the GPS/INS; yaw and roll rate [rad/s] from the gyros
    # the hydraulic brake torque applied per wheel [N·m] (≤ 0; the brake layouts)
    brake: np.ndarray | None = None
    # the motor torque applied per wheel [N·m] (after the layout's split and the slip control):
    # with ``brake``, what the wheel got; ``torque_cmd`` is the request before both
    motor: np.ndarray | None = None
    u_meas: np.ndarray | None = None
    v_meas: np.ndarray | None = None
    u_dot_meas: np.ndarray | None = None
    v_dot_meas: np.ndarray | None = None
    yaw_rate_meas: np.ndarray | None = None
    roll_rate_meas: np.ndarray | None = None
    # what ran: plant, controller's model, tunings, sensors, seed, step (SI, as dicts), so that
    # the run can be repeated (the CLI writes it to run.json)
    setup: dict | None = None
    # the lane change's course (a DoubleLaneChange) and the cones the body hit, (section,
    # side) → first point; None for other maneuvers
    course: object = None
    cone_crossings: dict | None = None

    @property
    def cone_hits(self) -> int | None:
        """Cone boundaries hit in an ISO 3888-1 lane change (None for other maneuvers)."""
        return None if self.cone_crossings is None else len(self.cone_crossings)

    # --- verdicts --------------------------------------------------------------------------
    @property
    def two_inch_lift(self) -> bool:
        """Both wheels of one side ≥ 5.08 cm off the ground at the same time (NHTSA)."""
        if self.ended == "two_inch_lift":   # the plant stopped the run at that step
            return True
        left = np.minimum(self.lift[:, 0], self.lift[:, 2])
        right = np.minimum(self.lift[:, 1], self.lift[:, 3])
        return bool(np.any(left >= TWO_INCH) or np.any(right >= TWO_INCH))

    def key_figures(self) -> dict:
        """The run's key figures with the names of docs/theory.md §10 (degrees, mph, µs at this edge)."""
        err = (self.roll_est - self.roll) * RAD_TO_DEG
        # the estimate is judged while the vehicle is on its wheels (it is not meant for a
        # vehicle on its side)
        ok = np.abs(self.roll) < math.radians(20)
        err = err[ok] if np.any(ok) else err
        steps = self.mpc_step_s * 1e6
        return {
            "maneuver": self.maneuver,
            "controller": self.controller,
            "sensors": self.sensors,
            "entry_speed_mph": self.speed_entry / MPH,
            "peak_abs_ri_true": float(np.max(np.abs(self.ri_true))),
            # what the MPC predicted; without a controller nothing was predicted (JSON null)
            "peak_abs_ri_predicted": float(np.nanmax(np.abs(self.ri_predicted))) if np.any(np.isfinite(self.ri_predicted)) else float("nan"),
            "peak_abs_ri_eq16": float(np.max(np.abs(self.ri_eq16))),
            "peak_abs_roll_deg": float(np.max(np.abs(self.roll)) * RAD_TO_DEG),
            "two_inch_lift": self.two_inch_lift,
            "rolled_over": bool(self.rolled_over),
            "roll_est_rms_deg": float(np.sqrt(np.mean(err**2))),
            "roll_est_max_err_deg": float(np.max(np.abs(err))),
            "peak_abs_sideslip_deg": float(np.max(np.abs(self.sideslip)) * RAD_TO_DEG),
            "exit_speed_mph": float(self.u[-1] / MPH),
            # no controller, no steps: not a number (JSON null), not a zero time
            "mpc_step_us_median": float(np.median(steps)) if len(steps) else float("nan"),
            "mpc_step_us_max": float(np.max(steps)) if len(steps) else float("nan"),
            "mpc_steps_solved": int(np.sum(self.mpc_status == "solved")) if len(self.mpc_status) else 0,
            "mpc_steps": int(len(self.mpc_status)),
            "peak_abs_adjustment_nm": float(np.max(np.abs(self.adjustment))),
            **({"cone_hits": self.cone_hits} if self.cone_crossings is not None else {}),
        }

    # --- files -----------------------------------------------------------------------------
    def series(self) -> dict:
        """The time series by CSV column name: the field, the wheel (fl, fr, rl, rr) for the
        per-wheel ones, and the unit (:data:`UNITS`), e.g. ``roll_rad``, ``fz_fl_N``."""
        cols = {}
        for f in fields(self):
            v = getattr(self, f.name)
            if isinstance(v, np.ndarray) and len(v) == len(self.t) and f.name not in ("mpc_t",):
                unit = UNITS[f.name]
                tail = f"_{unit}" if unit else ""
                if v.ndim == 2:
                    for i, w in enumerate(("fl", "fr", "rl", "rr")):
                        cols[f"{f.name}_{w}{tail}"] = v[:, i]
                else:
                    cols[f"{f.name}{tail}"] = v
        return cols

    def to_csv(self, path) -> None:
        """Time series, one row per plant step, SI units, each column named after its field and
        unit (:data:`UNITS`: ``t_s``, ``u_mps``, ``roll_rad``, ``a_y_mps2``, ``torque_cmd_fl_Nm``;
        no suffix for a dimensionless one, e.g. ``ri_true``)."""
        cols = self.series()
        names = list(cols)
        with open(path, "w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(names)
            for row in zip(*(cols[n] for n in names)):
                w.writerow([f"{x:.9g}" for x in row])

    def plot(self, path, other: "RunResult | None" = None) -> None:
        """Figures like the paper's, this run (and ``other``, e.g. controller off) overlaid; a
        lane change also gets its path with the cones, ``<path>_path.png``."""
        from pathlib import Path
        runs = [r for r in (other, self) if r is not None]
        from rollmpc.report import plot_path, plot_runs
        plot_runs(runs, path)
        if self.course is not None:
            p = Path(path)
            plot_path(runs, p.with_name(p.stem + "_path.png"))

    def opposing_yaw_share(self, threshold: float = 200.0) -> float:
        """Share of the samples with a torque adjustment's yaw moment above ``threshold`` [N·m]
        in which that moment opposes the yaw rate (the paper's Fig. 9 and 16), with the arms of
        eq. 10 for the controller's model; NaN when the controller never acted."""
        v = (self.setup or {}).get("controller_model")
        if v is None:
            return float("nan")
        c, s = np.cos(self.delta), np.sin(self.delta)
        arms = np.stack([(2 * v["l_f"] * s - v["w_f"] * c), (2 * v["l_f"] * s + v["w_f"] * c),
                         -v["w_r"] * np.ones_like(c), v["w_r"] * np.ones_like(c)], axis=1) / (2 * v["r_e"])
        mz = np.sum(arms * self.adjustment, axis=1)
        active = np.abs(mz) > threshold
        if not np.any(active):
            return float("nan")
        return float(np.mean(np.sign(mz[active]) != np.sign(self.yaw_rate[active])))
