"""Results of a run as numpy arrays, their key figures (SPEC §10), CSV and figures like the
paper's (Fig. 5, 7, 8, 9, 13)."""
from __future__ import annotations

import csv
import math
from dataclasses import dataclass, fields

import numpy as np

DEG = 180.0 / math.pi
MPH = 0.44704
TWO_INCH = 0.0508


# The unit of each time series in the CSV column names: s, m, rad, mps (m/s), radps (rad/s),
# mps2 (m/s²), N, Nm (N·m); "" for a dimensionless one.
UNITS = {
    "t": "s", "handwheel": "rad", "delta": "rad", "u": "mps", "v": "mps", "yaw_rate": "radps", "roll": "rad",
    "roll_rate": "radps", "phi": "rad", "theta": "rad", "roll_est": "rad", "a_x": "mps2", "a_y": "mps2",
    "a_y_meas": "mps2", "ri_true": "", "ri_eq16": "", "ri_predicted": "", "sideslip": "rad", "x": "m", "y": "m",
    "psi": "rad", "slack": "", "est_degraded": "", "gamma2": "", "fz": "N", "lift": "m", "torque_cmd": "Nm",
    "adjustment": "Nm", "driver_torque": "Nm", "u_meas": "mps", "v_meas": "mps", "u_dot_meas": "mps2",
    "v_dot_meas": "mps2", "yaw_rate_meas": "radps", "roll_rate_meas": "radps",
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
    # the sensor preset (SensorParams.name)
    sensors: str = "perfect"
    # what the sensors gave at each plant step (the last sample: IMU rate, GPS/INS rate):
    # u, v [m/s], u̇, v̇ [m/s²] from the GPS/INS; yaw and roll rate [rad/s] from the gyros
    u_meas: np.ndarray | None = None
    v_meas: np.ndarray | None = None
    u_dot_meas: np.ndarray | None = None
    v_dot_meas: np.ndarray | None = None
    yaw_rate_meas: np.ndarray | None = None
    roll_rate_meas: np.ndarray | None = None
    # what ran: plant, controller's model, tunings, sensors, seed, step (SI, as dicts), so that
    # the run can be repeated (the CLI writes it to run.json)
    setup: dict | None = None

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
        """The run's key figures with the names of SPEC §10 (degrees, mph, µs at this edge)."""
        err = (self.roll_est - self.roll) * DEG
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
            "peak_abs_ri_predicted": float(np.nanmax(np.abs(self.ri_predicted))) if np.any(np.isfinite(self.ri_predicted)) else float(np.max(np.abs(self.ri_eq16))),
            "peak_abs_ri_eq16": float(np.max(np.abs(self.ri_eq16))),
            "peak_abs_roll_deg": float(np.max(np.abs(self.roll)) * DEG),
            "two_inch_lift": self.two_inch_lift,
            "rolled_over": bool(self.rolled_over),
            "roll_est_rms_deg": float(np.sqrt(np.mean(err**2))),
            "roll_est_max_err_deg": float(np.max(np.abs(err))),
            "peak_abs_sideslip_deg": float(np.max(np.abs(self.sideslip)) * DEG),
            "exit_speed_mph": float(self.u[-1] / MPH),
            # no controller, no steps: not a number (JSON null), not a zero time
            "mpc_step_us_median": float(np.median(steps)) if len(steps) else float("nan"),
            "mpc_step_us_max": float(np.max(steps)) if len(steps) else float("nan"),
            "mpc_steps_solved": int(np.sum(self.mpc_status == "solved")) if len(self.mpc_status) else 0,
            "mpc_steps": int(len(self.mpc_status)),
            "peak_abs_adjustment_nm": float(np.max(np.abs(self.adjustment))),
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
        """Figures like the paper's, this run (and ``other``, e.g. controller off) side by side."""
        plot_runs([r for r in (other, self) if r is not None], path)


def _pyplot():
    """matplotlib's pyplot on the file-only Agg backend, imported on first use."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def _save(fig, path) -> None:
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    _pyplot().close(fig)


def plot_runs(runs: list, path) -> None:
    plt = _pyplot()

    rows = [
        ("handwheel [deg] / a_y [m/s²]", lambda r, ax: (ax.plot(r.t, r.handwheel * DEG / 10, label="handwheel/10"),
                                                      ax.plot(r.t, r.a_y, label="a_y"))),
        ("roll [deg] / roll rate [deg/s]/10", lambda r, ax: (ax.plot(r.t, r.roll * DEG, label="roll, truth"),
                                      ax.plot(r.t, r.roll_est * DEG, "--", label="roll, estimate"),
                                      ax.plot(r.t, r.roll_rate * DEG / 10, ":", label="roll rate/10"))),
        ("RI [-]", lambda r, ax: (ax.plot(r.t, r.ri_true, label="true (eq. 15)"),
                                  ax.plot(r.t, r.ri_eq16, "--", label="eq. 16"),
                                  [ax.axhline(s * r.ri_max, color="k", lw=0.6, ls=":") for s in (1, -1)
                                   if math.isfinite(r.ri_max)])),
        ("torque adjustment [N·m]", lambda r, ax: [ax.plot(r.t, r.adjustment[:, i], label=w)
                                                   for i, w in enumerate(("fl", "fr", "rl", "rr"))]),
        ("yaw rate [deg/s] / sideslip [deg]", lambda r, ax: (ax.plot(r.t, r.yaw_rate * DEG, label="yaw rate"),
                                                            ax.plot(r.t, r.sideslip * DEG, label="sideslip"))),
        # eq. 4's blend: 0 trusts the kinematics (eq. 1), 1 the roll dynamics (eq. 3)
        ("estimator blend Γ₂ [-]", lambda r, ax: ax.plot(r.t, r.gamma2, label=f"Γ₂ (sensors {r.sensors})")
         if r.gamma2 is not None else ()),
    ]
    fig, axes = plt.subplots(len(rows), len(runs), figsize=(6 * len(runs), 2.3 * len(rows)), sharex="col", squeeze=False)
    for j, r in enumerate(runs):
        axes[0, j].set_title(f"{r.maneuver}, controller {'on' if r.controller else 'off'}"
                             f"{', rolled over' if r.rolled_over else ''}")
        for i, (label, fn) in enumerate(rows):
            ax = axes[i, j]
            fn(r, ax)
            ax.set_ylabel(label, fontsize=8)
            ax.grid(alpha=0.3)
            ax.legend(fontsize=7, loc="upper right")
        axes[-1, j].set_xlabel("t [s]")
    _save(fig, path)


def plot_sism(res, path) -> None:
    """Fig. 4: handwheel angle against lateral acceleration, with the 0.1–0.375 g fit."""
    plt = _pyplot()

    fig, ax = plt.subplots(figsize=(6, 4))
    for run, swa, label in ((res.left, res.swa_left, "left"), (res.right, res.swa_right, "right")):
        ay = np.abs(run.a_y) / 9.81
        ax.plot(ay, np.abs(run.handwheel) * DEG, lw=1, label=f"{label}: SWA_0.3g = {swa * DEG:.2f} deg")
        ax.plot([0.3], [swa * DEG], "o")
    ax.axvspan(0.1, 0.375, alpha=0.1)
    ax.set_xlabel("|a_y| [g]")
    ax.set_ylabel("|handwheel| [deg]")
    ax.set_xlim(0, 0.9)
    ax.set_ylim(0, 200)
    ax.grid(alpha=0.3)
    ax.legend()
    _save(fig, path)


def plot_mpc_time(run, path) -> None:
    """Fig. 17: time per MPC step and its iterations."""
    plt = _pyplot()

    fig, ax = plt.subplots(figsize=(6, 3))
    ax.plot(run.mpc_t, run.mpc_step_s * 1e6, lw=1, label="step time [µs]")
    ax2 = ax.twinx()
    ax2.plot(run.mpc_t, run.mpc_iterations, "k:", lw=0.8, label="iterations")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("MPC step [µs]")
    ax2.set_ylabel("QP iterations")
    ax.set_title(f"MPC time per step, {run.maneuver}")
    ax.grid(alpha=0.3)
    _save(fig, path)


def write_report(out, sism_res, pairs: dict, seconds: float):
    """Markdown report: the figures and a table of the key figures, controller off beside on."""
    from pathlib import Path

    out = Path(out)
    plot_sism(sism_res, out / "sism.png")
    lines = ["# rollmpc demo report", "",
             f"SISM at 50 mph: SWA_0.3g left {sism_res.swa_left * DEG:.2f} deg, right {sism_res.swa_right * DEG:.2f} deg "
             f"(paper 26.76 / 26.51); fishhook amplitude 6.5 x average = {6.5 * sism_res.swa * DEG:.1f} deg (paper 173.1).",
             "", "![SISM](sism.png)", ""]
    keys = ["peak_abs_ri_true", "peak_abs_ri_eq16", "peak_abs_roll_deg", "two_inch_lift", "rolled_over",
            "roll_est_rms_deg", "roll_est_max_err_deg", "peak_abs_sideslip_deg", "exit_speed_mph",
            "mpc_step_us_median", "mpc_step_us_max"]
    for i, (name, (off, on)) in enumerate(pairs.items()):
        stem = f"run{i}"
        plot_runs([off, on], out / f"{stem}.png")
        off.to_csv(out / f"{stem}_off.csv")
        on.to_csv(out / f"{stem}_on.csv")
        plot_mpc_time(on, out / f"{stem}_mpc_time.png")
        a, b = off.key_figures(), on.key_figures()
        lines += [f"## {name}", "", "| figure | controller off | controller on |", "|---|---|---|"]
        for k in keys:
            fa, fb = a[k], b[k]
            fmt = (lambda v: "yes" if v else "no") if isinstance(fa, bool) else (
                lambda v: f"{v:.3f}" if math.isfinite(v) else "-")
            lines.append(f"| {k} | {fmt(fa)} | {fmt(fb)} |")
        lines += ["", f"![{name}]({stem}.png)", "", f"![MPC time]({stem}_mpc_time.png)", ""]
    lines.append(f"Generated in {seconds:.0f} s; time series in the CSV files beside this report (SI units).")
    path = out / "report.md"
    path.write_text("\n".join(lines) + "\n")
    return path


def plot_montecarlo(rows: list, path) -> None:
    """Histogram of the peak true |RI| over the draws, controller off and on."""
    plt = _pyplot()

    fig, ax = plt.subplots(figsize=(6, 3.5))
    bins = np.linspace(0.4, 1.0, 25)
    for tag in ("off", "on"):
        ax.hist([r[f"peak_abs_ri_{tag}"] for r in rows], bins=bins, alpha=0.6, label=f"controller {tag}")
    ax.set_xlabel("peak |RI| (true)")
    ax.set_ylabel("runs")
    ax.set_title(f"50 mph fishhook, {len(rows)} uncertain plants")
    ax.legend()
    _save(fig, path)
