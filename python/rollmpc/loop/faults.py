"""Faults in the closed loop (robustness issue): sensors that lie, actuators that die, a missed
deadline, a failed QP. A fault acts in a time window; ``simulate(..., faults=[...])`` applies it.

What the loop does with each (documented behaviour, asserted by the tests):
- invalid IMU or GPS/INS values (NaN, out of range) reach the estimator and the MPC, which run in
  their tolerant mode: the estimator replaces the bad signal (no GPS or yaw rate: eq. 3 alone;
  no a_y: stationary value held; no roll rate: the observer integrates zero) and reports it; the
  MPC holds its last valid adjustment for 5 samples (100 ms), then applies none, status
  "degraded";
- an IMU dropout delivers no samples: the estimator is simply not updated, and its next update
  spans the gap (its discretisation is exact for any dt); the MPC uses the last measurements;
- GPS lost: the MPC carries on with the last good u and v (speed changes slowly; v enters only
  the slip angles), the estimator gets no velocities and relies on eq. 3;
- a dead motor: its limits become 0 in the plant and the controller is told (set_motor_limits);
  a motor silently saturating: the plant limits it, the controller does not know;
- a missed deadline: that MPC step is skipped and the last adjustment held;
- a forced QP failure: the step is solved with a one-iteration cap, so both solvers fail and the
  status path applies the driver's torque only.
"""
from __future__ import annotations

from dataclasses import dataclass

from rollmpc.units import DEG_TO_RAD as DEG
NAN = float("nan")


@dataclass
class Fault:
    name: str
    t0: float                 # s, start
    duration: float           # s
    kind: str                 # what it does, see apply_*
    signal: str = ""          # IMU/GPS channel for sensor faults
    value: float = 0.0        # bias step size, saturation level...
    wheel: int = 0

    def active(self, t: float) -> bool:
        return self.t0 <= t < self.t0 + self.duration

    # --- sensors -------------------------------------------------------------------------
    def apply_imu(self, t: float, meas: dict, last: dict) -> dict | None:
        """The IMU sample as delivered, or None for no sample (dropout)."""
        if not self.active(t) or self.kind not in ("nan_burst", "dropout", "stuck", "bias"):
            return meas
        if self.kind == "dropout":
            return None
        m = dict(meas)
        if self.kind == "nan_burst":
            # every other sample NaN
            if int(round((t - self.t0) * 100)) % 2 == 0:
                m[self.signal] = NAN
        elif self.kind == "stuck":
            m[self.signal] = last.setdefault(("stuck", self.signal), meas[self.signal])
        elif self.kind == "bias":
            m[self.signal] = meas[self.signal] + self.value
        return m

    def apply_gps(self, t: float, gps: dict) -> dict:
        if self.kind == "gps_lost" and self.active(t):
            return {k: NAN for k in gps}
        return gps

    # --- actuators and computation ------------------------------------------------------------
    def motor_limits(self, t: float, t_min: float, t_max: float):
        """(plant limits, limits told to the controller) per wheel, or None when healthy."""
        if self.kind not in ("motor_dead", "motor_saturating") or not self.active(t):
            return None
        lo, hi = [t_min] * 4, [t_max] * 4
        if self.kind == "motor_dead":
            lo[self.wheel] = hi[self.wheel] = 0.0
            return (lo, hi), (lo, hi)
        lo[self.wheel], hi[self.wheel] = self.value * t_min, self.value * t_max
        return (lo, hi), ([t_min] * 4, [t_max] * 4)

    def skip_mpc(self, t: float) -> bool:
        return self.kind == "missed_deadline" and self.active(t)

    def force_qp_failure(self, t: float) -> bool:
        return self.kind == "qp_failure" and self.active(t)


class Faults:
    """The run's faults applied together, as the closed loop asks for them: each sample goes
    through every fault in turn; the first active actuator fault sets the motors' limits."""

    def __init__(self, faults=()):
        self.faults = tuple(faults)
        self._memory: dict = {}

    def gps(self, t: float, gps: dict) -> dict:
        for f in self.faults:
            gps = f.apply_gps(t, gps)
        return gps

    def imu(self, t: float, sample: dict) -> dict | None:
        """The IMU sample as delivered, or None (a dropout)."""
        for f in self.faults:
            sample = f.apply_imu(t, sample, self._memory) if sample is not None else None
        return sample

    def motor_limits(self, t: float, t_min: float, t_max: float):
        """(plant limits, limits told to the controller) of the first active actuator fault, or None."""
        return next((x for x in (f.motor_limits(t, t_min, t_max) for f in self.faults) if x is not None), None)

    def skip_mpc(self, t: float) -> bool:
        return any(f.skip_mpc(t) for f in self.faults)

    def force_qp_failure(self, t: float) -> bool:
        return any(f.force_qp_failure(t) for f in self.faults)

    @property
    def any_qp_failure(self) -> bool:
        return any(f.kind == "qp_failure" for f in self.faults)


def fault_set(t_critical: float) -> list[Fault]:
    """The faults of the robustness issue, timed to hit the maneuver's critical phase."""
    t = t_critical
    return [
        Fault("roll rate NaN burst (0.3 s)", t, 0.3, "nan_burst", "roll_rate"),
        Fault("a_y NaN burst (0.3 s)", t, 0.3, "nan_burst", "a_y"),
        Fault("IMU dropout (100 ms)", t, 0.1, "dropout"),
        Fault("roll rate stuck (1 s)", t, 1.0, "stuck", "roll_rate"),
        Fault("a_y stuck (1 s)", t, 1.0, "stuck", "a_y"),
        Fault("a_y bias step +0.5 m/s²", t, 1e9, "bias", "a_y", 0.5),
        Fault("roll rate bias step +1°/s", t, 1e9, "bias", "roll_rate", 1.0 * DEG),
        Fault("GPS lost (1 s)", t, 1.0, "gps_lost"),
        Fault("motor fl dead", 0.0, 1e9, "motor_dead", wheel=0),
        Fault("motor fr saturating at 50 % (unknown)", 0.0, 1e9, "motor_saturating", value=0.5, wheel=1),
        Fault("missed deadline (one MPC step)", t, 0.02, "missed_deadline"),
        Fault("forced QP failure (100 ms)", t, 0.1, "qp_failure"),
    ]


def campaign(seed: int = 0) -> list[dict]:
    """Every fault on the controlled 50 mph fishhook and the controlled 55 km/h lane change, beside
    the healthy run: roll-over, peak |RI|, peak roll, how long the MPC and the estimator were
    degraded, what the MPC reported."""
    import numpy as np

    from rollmpc.studies import experiments as ex
    from rollmpc.studies.monte_defaults import FISHHOOK_AMPLITUDE
    from rollmpc.params import MpcTuning
    from rollmpc.plants.ours.params import PlantParams

    cases = {
        "fishhook 50 mph": (lambda fs: ex.fishhook(50.0, FISHHOOK_AMPLITUDE, seed=seed, faults=fs),
                            PlantParams.paper_equinox(), MpcTuning.paper_simulation(), 1.0),
        "DLC 55 km/h": (lambda fs: ex.double_lane_change(seed=seed, faults=fs),
                        PlantParams.paper_equinox(ex.EXP_HCG), MpcTuning.paper_double_lane_change(), 6.8),
    }
    rows = []
    for name, (run, pp, tune, t_crit) in cases.items():
        for f in [None, *fault_set(t_crit)]:
            r = run([f] if f else [])
            kf = r.key_figures()
            rows.append({
                "maneuver": name, "fault": f.name if f else "none (healthy)",
                "rolled_over": kf["rolled_over"], "two_inch_lift": kf["two_inch_lift"],
                "peak_abs_ri_true": kf["peak_abs_ri_true"], "peak_abs_roll_deg": kf["peak_abs_roll_deg"],
                "mpc_degraded_s": float(np.sum(r.mpc_status == "degraded") * tune.ts),
                "estimator_degraded_s": float(np.sum(r.est_degraded) * (r.t[1] - r.t[0])),
                "mpc_statuses": sorted(set(r.mpc_status)),
                "torque_finite": bool(np.all(np.isfinite(r.torque_cmd))),
                # the layout's box: the motors' range, and the hydraulic brakes' below it
                "torque_within_limits": bool(np.all(r.torque_cmd <= pp.t_max + 1e-6)
                                             and np.all(r.torque_cmd >= pp.t_min - r.setup["controller_model"]["brake_max"] - 1e-6)
                                             and np.all(r.brake <= 0.0)
                                             and np.all(r.brake >= -r.setup["controller_model"]["brake_max"] - 1e-6)),
                "_run": r,
            })
    return rows
