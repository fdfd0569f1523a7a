"""Wall time of rollmpc.RolloverMpc.step called from Python (docs/performance.md).

1. Hot loop over the recorded operating points, per solver.
2. Between our plant's steps: the closed-loop 50 mph fishhook and the ISO lane change through
   ``simulate``, which times each ``step`` call with ``time.perf_counter`` between the plant's
   Python steps (``RunResult.mpc_step_s``): the caches and branch predictors hold the plant's
   work, as on a car between tasks. Then the ratios that carry over to another host: each
   solver's p50 over the active set's, in the same run.
3. The parts of such a call (``--parts``, also printed last by default): after 20 steps of our
   plant each, a pair of ``perf_counter`` calls, ``math.hypot`` and numpy's ``drv @ drv`` (what
   any call into compiled code pays there), a getter of the controller (Python's call into the
   extension), a step below ``min_speed`` (the whole binding: arguments, the torque array, the
   result object, the timers; no model, no solve) and a full step, its arguments by position as
   ``simulate`` passes them, and the same step with ``strict`` and ``lateral_accel`` as keywords.
4. ``--call-forms``: two controllers stepped alternately on the same points after the same plant
   steps, one called with keywords, one by position (in one process, so both see the same load).

Run: python benches/python_step.py [--parts | --call-forms]
Instructions of the binding (host-independent): python tools/python_call.py under callgrind.
"""
import math
import sys
import time

import numpy as np

import rollmpc
from compare import load
from rollmpc.studies.experiments import double_lane_change
from rollmpc.studies.maneuvers import MPH, Fishhook

SOLVERS = ("active_set", "dense", "clarabel")


def plant_and_points():
    """The paper's simulation tuning, the controlled 50 mph fishhook's MPC inputs, the Equinox's
    plant parameters and a plant of ours to step between the calls."""
    tune = rollmpc.MpcTuning.paper_simulation()
    pts = rollmpc.simulate(Fishhook(speed=50 * MPH), mpc_tuning=tune, seed=0).mpc_inputs
    pp = rollmpc.PlantParams.paper_equinox()
    plant = rollmpc.Plant(pp, 22.0)
    plant.set_inputs(30.0)
    return tune, pts, pp, plant


def alternate(mpcs, plant, pts, passes, again=False):
    """Wall times [s] of each controller's step on every point, after 20 steps of `plant`, the
    controllers taking turns (which goes first alternates). `mpcs`: name -> (controller, True to
    pass `strict` and `lateral_accel` as keywords, else every argument by position). `again`:
    each also steps the same point once more right after all of them (under "<name> again")."""
    walls = {key: [] for name in mpcs for key in ((name, name + " again") if again else (name,))}
    names = list(mpcs)
    for rep in range(passes):
        for mpc, _ in mpcs.values():
            mpc.reset()
        for k, p in enumerate(pts):
            st, drv = tuple(float(x) for x in p[:6]), np.array(p[6:10])
            order = names if (k + rep) % 2 == 0 else names[::-1]
            for name in order:
                for _ in range(20):
                    plant.step()
                walls[name].append(timed_step(*mpcs[name], st, drv))
            if again:
                for name in order:
                    walls[name + " again"].append(timed_step(*mpcs[name], st, drv))
    return walls


def timed_step(mpc, keywords, st, drv):
    """Wall time [s] of one step on state `st` with driver torques `drv`, `strict` and
    `lateral_accel` passed as keywords or every argument by position. Only the call is timed."""
    if keywords:
        t0 = time.perf_counter()
        mpc.step(*st, drv, strict=False, lateral_accel=None)
    else:
        t0 = time.perf_counter()
        mpc.step(*st, drv, None, False, None)
    return time.perf_counter() - t0


def print_walls(walls, width):
    """p50 / p90 / p99 of each list of wall times, in µs."""
    for name, acc in walls.items():
        w = np.array(acc) * 1e6
        print(f"  {name:{width}s} p50 {np.median(w):6.1f} us, p90 {np.percentile(w, 90):6.1f} us, "
              f"p99 {np.percentile(w, 99):6.1f} us (n={len(w)})")


def call_parts():
    """Wall time of the parts of a step's call, each after 20 steps of our plant (µs)."""
    tune, pts, pp, plant = plant_and_points()
    mpc, idle = rollmpc.RolloverMpc(pp.prediction_params(), tune), rollmpc.RolloverMpc(pp.prediction_params(), tune)
    # the keyword call on a controller of its own: on `mpc` it would re-solve the state the step
    # before it just solved, from its own working set
    mpc_kw = rollmpc.RolloverMpc(pp.prediction_params(), tune)
    below = 0.5 * tune.min_speed
    # the floor any call into compiled code pays here: a C function of another extension module
    # (math's) and numpy on four numbers
    parts = {"perf_counter pair": [], "math.hypot (another module)": [], "numpy: drv @ drv": [], "a getter": [],
             "a step below min_speed (binding only)": [], "a step": [], "a step, keyword arguments": []}
    for _ in range(3):
        mpc.reset()
        mpc_kw.reset()
        for p in pts:
            st, drv = tuple(float(x) for x in p[:6]), np.array(p[6:10])
            for name, acc in parts.items():
                for _ in range(20):
                    plant.step()
                if name == "perf_counter pair":
                    t0 = time.perf_counter()
                elif name == "math.hypot (another module)":
                    t0 = time.perf_counter()
                    math.hypot(1.0, 2.0)
                elif name == "numpy: drv @ drv":
                    t0 = time.perf_counter()
                    drv @ drv
                elif name == "a getter":
                    t0 = time.perf_counter()
                    idle.fallback_count
                elif name.startswith("a step below"):
                    t0 = time.perf_counter()
                    idle.step(below, *st[1:], drv, None, False, None)
                elif name == "a step":
                    t0 = time.perf_counter()
                    mpc.step(*st, drv, None, False, None)
                else:
                    t0 = time.perf_counter()
                    mpc_kw.step(*st, drv, strict=False, lateral_accel=None)
                acc.append(time.perf_counter() - t0)
    print("the parts of a call, each after 20 steps of our plant:")
    for name, acc in parts.items():
        w = np.array(acc) * 1e6
        print(f"  {name:38s} p50 {np.median(w):6.1f} us, p99 {np.percentile(w, 99):6.1f} us (n={len(w)})")


def call_forms(passes=4):
    """p50 / p90 / p99 of a step after 20 plant steps, called with keywords and by position (µs):
    two controllers on the same points, alternating which goes first."""
    tune, pts, pp, plant = plant_and_points()
    mpcs = {form: (rollmpc.RolloverMpc(pp.prediction_params(), tune), form == "keywords")
            for form in ("keywords", "by position")}
    walls = alternate(mpcs, plant, pts, passes)
    print("a step after 20 plant steps, the two call forms alternating:")
    print_walls(walls, 12)


if __name__ == "__main__":
    if "--parts" in sys.argv:
        call_parts()
        sys.exit()
    if "--call-forms" in sys.argv:
        call_forms()
        sys.exit()
    print("hot loop over the recorded points (5 passes):")
    hot_p50 = {}
    for solver in SOLVERS:
        walls, rust = [], []
        for trace in ("fishhook_50mph", "dlc_55kmh"):
            veh, tune, pts = load(trace)
            mpc = rollmpc.RolloverMpc(veh, tune.replace(solver=solver))
            args = [(tuple(p[:6]), np.ascontiguousarray(p[6:10])) for p in pts]
            for _ in range(5):
                mpc.reset()
                for st, drv in args:
                    t0 = time.perf_counter()
                    out = mpc.step(*st, drv)
                    walls.append(time.perf_counter() - t0)
                    rust.append(out.solve_time_s)
        w, r = np.array(walls) * 1e6, np.array(rust) * 1e6
        hot_p50[solver] = np.median(w)
        print(f"  solver={solver:10s}: Python call p50 {np.median(w):6.1f} us, p99 {np.percentile(w, 99):6.1f} us; "
              f"Rust time p50 {np.median(r):6.1f} us; overhead p50 {np.median(w - r):4.1f} us (n={len(w)})")
    print("between our plant's steps (closed loop, simulate):")
    between_p50 = {}
    for solver in SOLVERS[:2]:
        tune = rollmpc.MpcTuning.paper_simulation().replace(solver=solver)
        runs = [rollmpc.simulate(Fishhook(speed=50 * MPH), mpc_tuning=tune, seed=s) for s in range(3)]
        runs.append(double_lane_change(mpc_tuning=rollmpc.MpcTuning.paper_double_lane_change().replace(solver=solver)))
        w = np.concatenate([r.mpc_step_s for r in runs]) * 1e6
        between_p50[solver] = np.median(w)
        print(f"  solver={solver:10s}: Python call p50 {np.median(w):6.1f} us, p99 {np.percentile(w, 99):6.1f} us, "
              f"max {np.max(w):6.1f} us (n={len(w)}: 3 fishhooks at 50 mph, one ISO lane change)")
    print("ratios in this run (p50 over the active set's): hot " +
          ", ".join(f"{s} {hot_p50[s] / hot_p50['active_set']:.2f}" for s in SOLVERS[1:]) +
          f"; between our plant's steps dense {between_p50['dense'] / between_p50['active_set']:.2f}")
    call_parts()
