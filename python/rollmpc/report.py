"""Figures like the paper's (Fig. 5, 7, 8, 9, 13) of runs (:class:`rollmpc.loop.result.RunResult`), the
demo's report and the matrix's pictures."""
from __future__ import annotations

import math

import numpy as np

from rollmpc.units import G, RAD_TO_DEG


def pyplot():
    """matplotlib's pyplot on the file-only Agg backend, imported on first use."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def save_figure(fig, path) -> None:
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    pyplot().close(fig)


def _style(r):
    """Controller off: grey, thin; on: colour."""
    return dict(color="0.55", lw=0.9) if not r.controller else dict(lw=1.2)


def _tag(r) -> str:
    return f"{'on' if r.controller else 'off'}{', rolled over' if r.rolled_over else ''}"


def plot_runs(runs: list, path) -> None:
    """The paper's panels (Fig. 5–9, 12–16) with every run overlaid on the same axes: controller
    off in grey, on in colour; RI_max drawn and labelled; the MPC's prediction for the
    controlled run only."""
    plt = pyplot()
    on = [r for r in runs if r.controller]

    def steer(ax):
        for r in runs:
            st = _style(r)
            ax.plot(r.t, r.handwheel * RAD_TO_DEG, label=f"handwheel [deg], {_tag(r)}", **st)
        ax2 = ax.twinx()
        for r in runs:
            ax2.plot(r.t, r.a_y, ls="--", label=f"a_y [m/s²], {_tag(r)}", **_style(r))
        ax2.set_ylabel("a_y [m/s²] (dashed)", fontsize=8)

    def solid_dashed(ax, solid, solid_label, dashed, dashed_label):
        for r in runs:
            ax.plot(r.t, solid(r), label=f"{solid_label}, {_tag(r)}", **_style(r))
            ax.plot(r.t, dashed(r), ls="--", label=f"{dashed_label}, {_tag(r)}", **_style(r))

    def roll(ax):
        solid_dashed(ax, lambda r: r.roll * RAD_TO_DEG, "true", lambda r: r.roll_est * RAD_TO_DEG, "estimate")

    def ri(ax):
        for r in runs:
            ax.plot(r.t, r.ri_true, label=f"true (eq. 15), {_tag(r)}", **_style(r))
        for r in on:
            ax.plot(r.t, r.ri_predicted, ls=":", label="MPC prediction y₁, on", lw=1.0)
        for r in on[:1]:
            for s in (1, -1):
                ax.axhline(s * r.ri_max, color="k", lw=0.7, ls="-.")
            ax.text(r.t[0], r.ri_max, f" RI_max = {r.ri_max:.2f}", va="bottom", fontsize=7)
        ax.set_ylim(-1.1, 1.1)

    def torque(ax):
        for r in on:
            for i, w in enumerate(("fl", "fr", "rl", "rr")):
                ax.plot(r.t, r.adjustment[:, i], label=w, lw=1.0)

    def yaw(ax):
        solid_dashed(ax, lambda r: r.yaw_rate * RAD_TO_DEG, "yaw rate [deg/s]",
                     lambda r: r.sideslip * RAD_TO_DEG, "sideslip [deg]")

    def blend(ax):
        # eq. 4's blend: 0 trusts the kinematics (eq. 1), 1 the roll dynamics (eq. 3)
        for r in runs:
            if r.gamma2 is not None:
                ax.plot(r.t, r.gamma2, label=f"Γ₂ (sensors {r.sensors}), {_tag(r)}", **_style(r))

    rows = [("handwheel [deg]", steer), ("roll [deg]", roll), ("RI [-]", ri),
            ("torque adjustment [N·m]", torque), ("yaw rate, sideslip", yaw), ("estimator blend Γ₂ [-]", blend)]
    fig, axes = plt.subplots(len(rows), 1, figsize=(8, 2.4 * len(rows)), sharex=True)
    axes[0].set_title(f"{runs[0].maneuver}: controller " + " and ".join(_tag(r) for r in runs))
    for ax, (label, fn) in zip(axes, rows):
        fn(ax)
        ax.set_ylabel(label, fontsize=8)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=6, loc="upper right")
    axes[-1].set_xlabel("t [s]")
    save_figure(fig, path)


def plot_path(runs: list, path) -> None:
    """The lane change seen from above: the cones' lanes, each run's C.G. path, and where a body
    corner first crossed a lane boundary (×)."""
    plt = pyplot()
    course = next(r.course for r in runs if r.course is not None)
    xs = course.x_sections
    fig, ax = plt.subplots(figsize=(10, 3.2))
    for (a, b), (c, w) in zip(((xs[0], xs[1]), (xs[2], xs[3]), (xs[4], xs[5])),
                              ((0.0, course.lane_widths[0]), (course.offset, course.lane_widths[1]),
                               (0.0, course.lane_widths[2]))):
        cx = np.linspace(a, b, max(2, int((b - a) / 2.5) + 1))
        for side in (1, -1):
            ax.plot(cx, np.full_like(cx, c + side * w / 2), "^", color="tab:orange", ms=4)
    for r in runs:
        ax.plot(r.x + course.x0(), r.y, label=f"C.G. path, controller {_tag(r)}, {r.cone_hits} cone hits", **_style(r))
        for (sec, side), (x, y) in (r.cone_crossings or {}).items():
            ax.plot(x, y, "x", color="k" if r.controller else "0.55", ms=8)
    ax.set_xlim(xs[0] - 10, xs[5] + 10)
    ax.set_xlabel("x past the first gate [m]")
    ax.set_ylabel("y [m] (stretched)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="upper left")
    save_figure(fig, path)


def plot_sism(res, path) -> None:
    """Fig. 4: handwheel angle against lateral acceleration, with the 0.1–0.375 g fit."""
    plt = pyplot()

    fig, ax = plt.subplots(figsize=(6, 4))
    for run, swa, label in ((res.left, res.swa_left, "left"), (res.right, res.swa_right, "right")):
        ay = np.abs(run.a_y) / G
        ax.plot(ay, np.abs(run.handwheel) * RAD_TO_DEG, lw=1, label=f"{label}: SWA_0.3g = {swa * RAD_TO_DEG:.2f} deg")
        ax.plot([0.3], [swa * RAD_TO_DEG], "o")
    ax.axvspan(0.1, 0.375, alpha=0.1)
    ax.set_xlabel("|a_y| [g]")
    ax.set_ylabel("|handwheel| [deg]")
    ax.set_xlim(0, 0.9)
    ax.set_ylim(0, 200)
    ax.grid(alpha=0.3)
    ax.legend()
    save_figure(fig, path)


def plot_mpc_time(run, path) -> None:
    """Fig. 17: time per MPC step and its iterations."""
    plt = pyplot()

    fig, ax = plt.subplots(figsize=(6, 3))
    ax.plot(run.mpc_t, run.mpc_step_s * 1e6, lw=1, label="step time [µs]")
    ax2 = ax.twinx()
    ax2.plot(run.mpc_t, run.mpc_iterations, "k:", lw=0.8, label="iterations")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("MPC step [µs]")
    ax2.set_ylabel("QP iterations")
    ax.set_title(f"MPC time per step, {run.maneuver}")
    ax.grid(alpha=0.3)
    save_figure(fig, path)


def _f(v, fmt="{:.2f}") -> str:
    if isinstance(v, bool):
        return "yes" if v else "no"
    return fmt.format(v) if v is not None and math.isfinite(v) else "-"


def paper_vs_here(sism_res, pairs: dict) -> list[str]:
    """A table row per figure of the paper: what the paper reports, what this run shows."""
    by = {}
    for off, on in pairs.values():
        by["dlc" if on.course is not None else on.maneuver] = (off, on)
    rows = [("Fig. 4 (SISM)", "SWA_0.3g 26.76° left, 26.51° right",
             f"{sism_res.swa_left * RAD_TO_DEG:.2f}° left, {sism_res.swa_right * RAD_TO_DEG:.2f}° right")]

    def peak(r, name, scale=1.0):
        return float(np.nanmax(np.abs(getattr(r, name)))) * scale

    def peak_ay(off, on):
        return f"peak a_y off {peak(off, 'a_y'):.1f}, on {peak(on, 'a_y'):.1f} m/s²"

    if "fishhook" in by:
        off, on = by["fishhook"]
        rows += [
            ("Fig. 5 (fishhook steer, a_y)", "same steer off and on; a_y lower with the controller",
             peak_ay(off, on)),
            ("Fig. 6–7 (roll)", "off: rolls over (roll to 80°); on: roll about 6°; estimate on CarSim's",
             f"off: {'rolls over' if off.rolled_over else 'stays up'} (peak {peak(off, 'roll', RAD_TO_DEG):.0f}°); on: "
             f"{peak(on, 'roll', RAD_TO_DEG):.1f}°; estimate RMS {_f(on.key_figures()['roll_est_rms_deg'])}°"),
            ("Fig. 8 (RI)", "on: held after the counter-steer (RI_max 0.80); off: high, then roll-over",
             f"peak true RI off {peak(off, 'ri_true'):.2f}, on {peak(on, 'ri_true'):.2f}"),
            ("Fig. 9 (torques)", "the adjustments oppose the yaw rate",
             f"opposing in {100 * on.opposing_yaw_share():.0f} % of the active samples"),
        ]
    if "dlc" in by:
        off, on = by["dlc"]
        kf_off, kf_on = off.key_figures(), on.key_figures()
        rows += [
            ("Fig. 12 (DLC steer, a_y)", "similar steer; a_y peaks slightly lower with the controller",
             peak_ay(off, on)),
            ("Fig. 13 (yaw rate, sideslip)", "sideslip about 13° off, smaller on",
             f"sideslip off {kf_off['peak_abs_sideslip_deg']:.1f}°, on {kf_on['peak_abs_sideslip_deg']:.1f}°"
             + (" (more with the controller: not reproduced)" if kf_on["peak_abs_sideslip_deg"] > kf_off["peak_abs_sideslip_deg"] else "")),
            ("Fig. 14 (roll)", "estimate agrees with the suspension-travel measurement",
             f"estimate RMS {kf_on['roll_est_rms_deg']:.2f}°, max {kf_on['roll_est_max_err_deg']:.2f}°"),
            ("Fig. 15 (RI)", "on: limited near RI_max 0.65; eq. 16 agrees with the measured RI",
             f"peak true RI off {peak(off, 'ri_true'):.2f}, on {peak(on, 'ri_true'):.2f}; "
             f"largest eq. 16 − true gap {float(np.nanmax(np.abs(on.ri_eq16 - on.ri_true))):.2f}"),
            ("Fig. 16 (torques)", "the adjustments oppose the yaw rate",
             f"opposing in {100 * on.opposing_yaw_share():.0f} % of the active samples"),
            ("Fig. 17 (computation)", "more time when constraints are active (dSpace MicroAutoBox)",
             f"MPC step median {kf_on['mpc_step_us_median']:.0f} µs, max {kf_on['mpc_step_us_max']:.0f} µs (this machine)"),
            ("cones (ISO 3888-1)", "not reported",
             f"off {off.cone_hits}, on {on.cone_hits} boundary hits; the driver's reference path hits none "
             "(the pure-pursuit driver's tracking causes them, with or without the controller)"
             if off.cone_hits == on.cone_hits else f"off {off.cone_hits}, on {on.cone_hits} boundary hits"),
        ]
    if "flick" in by:
        off, on = by["flick"]
        rows += [
            ("Fig. 18 (flick steer, a_y)", "a_y peaks slightly lower with the controller",
             peak_ay(off, on)),
            ("Fig. 19 (yaw rate, sideslip)", "yaw rate slightly reduced (t ≈ 3.5 s)",
             f"peak yaw rate off {peak(off, 'yaw_rate', RAD_TO_DEG):.1f}, on {peak(on, 'yaw_rate', RAD_TO_DEG):.1f} °/s"),
            ("Fig. 20 (roll)", "roll slightly less with the controller; estimate agrees",
             f"peak roll off {peak(off, 'roll', RAD_TO_DEG):.1f}°, on {peak(on, 'roll', RAD_TO_DEG):.1f}°"),
            ("Fig. 21 (RI)", "on: held near RI_max 0.60",
             f"peak true RI off {peak(off, 'ri_true'):.2f}, on {peak(on, 'ri_true'):.2f}"),
        ]
    out = ["| paper's figure | paper | here |", "|---|---|---|"]
    out += [f"| {a} | {b} | {c} |" for a, b, c in rows]
    return out


def write_report(out, sism_res, pairs: dict, seconds: float, baselines: dict | None = None):
    """Markdown report: the paper against this run figure by figure, then the figures and a
    table of the key figures, controller off beside on and, where ``baselines`` (name → run)
    has the maneuver, beside the production-style roll stability control (``rsc``)."""
    from pathlib import Path

    out = Path(out)
    plot_sism(sism_res, out / "sism.png")
    lines = ["# rollmpc demo report", "",
             f"SISM at 50 mph: SWA_0.3g left {sism_res.swa_left * RAD_TO_DEG:.2f} deg, right {sism_res.swa_right * RAD_TO_DEG:.2f} deg "
             f"(paper 26.76 / 26.51); fishhook amplitude 6.5 x average = {6.5 * sism_res.swa * RAD_TO_DEG:.1f} deg (paper 173.1).",
             "", "## The paper's figures and this run", "", *paper_vs_here(sism_res, pairs), "",
             "![SISM](sism.png)", ""]
    keys = ["peak_abs_ri_true", "peak_abs_ri_predicted", "peak_abs_ri_eq16", "peak_abs_roll_deg", "two_inch_lift",
            "rolled_over", "roll_est_rms_deg", "roll_est_max_err_deg", "peak_abs_sideslip_deg", "exit_speed_mph",
            "cone_hits", "mpc_step_us_median", "mpc_step_us_max"]
    for i, (name, (off, on)) in enumerate(pairs.items()):
        stem = f"run{i}"
        on.plot(out / f"{stem}.png", other=off)
        off.to_csv(out / f"{stem}_off.csv")
        on.to_csv(out / f"{stem}_on.csv")
        plot_mpc_time(on, out / f"{stem}_mpc_time.png")
        a, b = off.key_figures(), on.key_figures()
        base = (baselines or {}).get(name)
        c = base.key_figures() if base is not None else None
        if base is not None:
            base.to_csv(out / f"{stem}_rsc.csv")
            lines += [f"## {name}", "", "| figure | controller off | controller on | rsc (production-style) |",
                      "|---|---|---|---|"]
        else:
            lines += [f"## {name}", "", "| figure | controller off | controller on |", "|---|---|---|"]
        for k in keys:
            if k not in a:
                continue
            fmt = "{:d}" if k == "cone_hits" else "{:.3f}"
            third = "" if c is None else f" {_f(c[k], fmt) if not k.startswith('mpc_') and k != 'peak_abs_ri_predicted' else '-'} |"
            lines.append(f"| {k} | {_f(a[k], fmt)} | {_f(b[k], fmt)} |{third}")
        lines += ["", f"![{name}]({stem}.png)", ""]
        if on.course is not None:
            lines += [f"![{name}, path]({stem}_path.png)", ""]
        lines += [f"![MPC time]({stem}_mpc_time.png)", ""]
    lines.append(f"Generated in {seconds:.0f} s; time series in the CSV files beside this report (SI units, "
                 "the unit in each column's name).")
    path = out / "report.md"
    path.write_text("\n".join(lines) + "\n")
    return path


def plot_montecarlo(rows: list, path) -> None:
    """Histogram of the peak true |RI| over the draws, controller off and on."""
    plt = pyplot()

    fig, ax = plt.subplots(figsize=(6, 3.5))
    bins = np.linspace(0.4, 1.0, 25)
    for tag in ("off", "on"):
        ax.hist([r[f"peak_abs_ri_{tag}"] for r in rows], bins=bins, alpha=0.6, label=f"controller {tag}")
    ax.set_xlabel("peak |RI| (true)")
    ax.set_ylabel("runs")
    ax.set_title(f"50 mph fishhook, {len(rows)} uncertain plants")
    ax.legend()
    save_figure(fig, path)


def plot_matrix(res: dict, folder, ri_max: float) -> list:
    """The validation matrix at a glance (``rollmpc validate`` writes both beside
    validation.md): ``validation_grid.png``, per controller (`rt`, derived models; the fitted
    models' default too) a grid of plants × (maneuver, speed) coloured by peak true RI, the
    cells with a wheel lifted ringed and a two-inch lift crossed; ``validation_scatter.png``, the
    peak RI against the yaw-rate loss where the uncontrolled car lifts a wheel, the default MPC
    and `rsc` side by side, the matrix's ``ri_max`` marked. Returns the files written."""
    from pathlib import Path
    plt = pyplot()
    folder = Path(folder)
    rows = [r for r in res["cells"] if "error" not in r and r.get("sensors", "rt") == res.get("sensors", ["rt"])[0]]
    key = lambda r: (r["plant"], r["maneuver"], r["speed_mph"])  # noqa: E731
    plants = list(dict.fromkeys(r["plant"] for r in rows))
    # the columns: each maneuver at each plant's lower and higher speed (the plants' speeds differ)
    speeds = {p: sorted({r["speed_mph"] for r in rows if r["plant"] == p}) for p in plants}
    cols = list(dict.fromkeys((r["maneuver"], speeds[r["plant"]].index(r["speed_mph"])) for r in rows))
    groups = [(c, "derived") for c in dict.fromkeys(r["controller"] for r in rows) if c != "off"]
    groups += [("default", m) for m in ("fitted", "curve") if any(r.get("model") == m for r in rows)]
    groups = [("off", "derived")] + groups
    fig, axes = plt.subplots(1, len(groups), figsize=(2.6 + 1.3 * len(groups), 0.3 * len(plants) + 2.2), sharey=True)
    axes = np.atleast_1d(axes)
    for ax, (ctl, model) in zip(axes, groups):
        grid = np.full((len(plants), len(cols)), np.nan)
        cell = {key(r): r for r in rows if r["controller"] == ctl and r.get("model", "derived") == model}
        for i, p in enumerate(plants):
            for j, (m, s) in enumerate(cols):
                r = cell.get((p, m, speeds[p][s])) if s < len(speeds[p]) else None
                if r is None:
                    continue
                grid[i, j] = r["peak_abs_ri_true"]
                if r["two_inch_lift"]:
                    ax.plot(j, i, "kx", ms=5, mew=1.2)
                elif r["lifted_wheel_s"] > 0:
                    ax.plot(j, i, "o", mfc="none", mec="k", ms=6, mew=0.9)
        im = ax.imshow(grid, vmin=0.4, vmax=1.0, cmap="viridis", aspect="auto")
        ax.set_title(ctl if model == "derived" else f"{ctl} [{model}]", fontsize=8)
        ax.set_xticks(range(len(cols)))
        ax.set_xticklabels([f"{m.replace('_', ' ')} {('lower', 'higher')[s] if s < 2 else s}" for m, s in cols],
                           rotation=90, fontsize=6)
        ax.set_yticks(range(len(plants)))
        ax.set_yticklabels(plants, fontsize=6)
    fig.colorbar(im, ax=axes.tolist(), shrink=0.8, label="peak true |RI| (o: a wheel lifted, x: two inches)")
    grid_path = folder / "validation_grid.png"
    fig.savefig(grid_path, dpi=90, bbox_inches="tight")
    plt.close(fig)
    off = {key(r): r for r in rows if r["controller"] == "off"}
    fig, ax = plt.subplots(figsize=(6, 4))
    for ctl, model, mk in (("default", "derived", "o"), ("rsc", "derived", "s"), ("default", "fitted", "^"),
                           ("default", "curve", "v")):
        pts = [(r["yaw_rate_loss"] * 100, r["peak_abs_ri_true"]) for r in rows
               if r["controller"] == ctl and r.get("model", "derived") == model
               and off.get(key(r), {}).get("lifted_wheel_s", 0) > 0]
        if pts:
            x, y = np.array(pts).T
            ax.scatter(x, y, marker=mk, s=14, alpha=0.7, label=ctl if model == "derived" else f"{ctl} [{model}]")
    ax.axhline(ri_max, color="k", lw=0.7, ls="--")
    ax.set_xlabel("yaw-rate loss against the uncontrolled car [%]")
    ax.set_ylabel("peak true |RI|")
    ax.set_title("where the uncontrolled car lifts a wheel", fontsize=9)
    ax.legend(fontsize=8)
    scatter_path = folder / "validation_scatter.png"
    save_figure(fig, scatter_path)
    return [grid_path, scatter_path]

