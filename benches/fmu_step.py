"""Cost of one FMU step, from FMPy and from C (docs/integration.md "Cost of a step").

FMPy: the 50 mph fishhook on our plant, closed by the FMU at h = 10 ms (the MPC every 20 ms);
each communication step timed as an importer pays it (fmi2SetReal of the 12 inputs, fmi2DoStep,
fmi2GetReal of the 4 torques), split into steps with and without an MPC sample, beside the
solve_time_s the FMU reports. C: examples/c/example.c against the release library (its
step_us_p50/p99 lines: rollmpc_mpc_step in a hot loop).

Run: python benches/fmu_step.py  (needs fmpy and a C compiler); the last table (ratios to the MPC
step inside the FMU, in the same run) is docs/integration.md's "Cost of a step".
"""
from __future__ import annotations

import os
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np

from rollmpc.fmu import build_fmu
from rollmpc.studies.maneuvers import MPH, Fishhook
from rollmpc.plants.ours.params import PlantParams
from rollmpc.loop.sensors import SensorParams, Sensors

ROOT = Path(__file__).resolve().parents[1]
INPUTS = ["u", "v", "yaw_rate", "roll_rate", "a_y", "u_dot", "v_dot", "steer",
          "driver_torque_fl", "driver_torque_fr", "driver_torque_rl", "driver_torque_rr"]


def fmpy_steps(path, repeats=3, h=0.01, dt=0.001):
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave
    md = read_model_description(str(path))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    unzip = extract(str(path))
    with_mpc, without, solve = [], [], []
    for rep in range(repeats):
        fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzip, modelIdentifier="rollmpc", instanceName=f"b{rep}")
        fmu.instantiate()
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        fmu.exitInitializationMode()
        vin, vout = [vr[n] for n in INPUTS], [vr[n] for n in ("torque_fl", "torque_fr", "torque_rl", "torque_rr")]
        vsolve = [vr["solve_time_s"]]
        pp = PlantParams.paper_equinox()
        man = Fishhook(speed=50 * MPH)
        plant = pp.build(man.speed, dt)
        sensors = Sensors(SensorParams.perfect(), 0)
        truth = plant.truth()
        for j in range(int(6.0 / h)):
            imu, gps = sensors.imu(truth), sensors.gps(truth)
            hw, drive = man.inputs(plant.t, dt, truth)
            values = [gps["u"], gps["v"], imu["yaw_rate"], imu["roll_rate"], imu["a_y"], gps["u_dot"], gps["v_dot"],
                      hw / pp.steering_ratio, drive, drive, drive, drive]
            t0 = time.perf_counter()
            fmu.setReal(vin, values)
            fmu.doStep(currentCommunicationPoint=j * h, communicationStepSize=h)
            torque = fmu.getReal(vout)
            wall = time.perf_counter() - t0
            (with_mpc if j % 2 == 0 else without).append(wall)
            if j % 2 == 0:
                solve.append(fmu.getReal(vsolve)[0])
            for k in range(int(round(h / dt))):
                if k:
                    hw, drive = man.inputs(plant.t, dt, truth)
                plant.set_inputs(hw, torque, (0.0,) * 4)
                plant.step()
                truth = plant.truth()
        fmu.terminate()
        fmu.freeInstance()
    return np.array(with_mpc) * 1e6, np.array(without) * 1e6, np.array(solve) * 1e6


def c_step():
    lib = ROOT / "target" / "release"
    subprocess.run(["cargo", "build", "--release", "--locked", "-p", "rollmpc-ffi"], cwd=ROOT, check=True)
    with tempfile.TemporaryDirectory() as d:
        exe = os.path.join(d, "example")
        subprocess.run(["cc", "-std=c99", "-D_POSIX_C_SOURCE=199309L", "-O2", "-I", str(ROOT / "crates/rollmpc-ffi/include"),
                        str(ROOT / "examples/c/example.c"), "-L", str(lib), "-lrollmpc", f"-Wl,-rpath,{lib}", "-o", exe],
                       check=True)
        out = subprocess.run([exe], capture_output=True, text=True, check=True).stdout
    kv = dict(line.split(" ", 1) for line in out.splitlines())
    return float(kv["step_us_p50"]), float(kv["step_us_p99"])


if __name__ == "__main__":
    with tempfile.TemporaryDirectory() as d:
        path = build_fmu(Path(d) / "rollmpc.fmu")
        w, wo, s = fmpy_steps(path)
    print("FMPy, 50 mph fishhook on our plant, h = 10 ms, between plant steps (3 runs):")
    print(f"  step with an MPC sample:    p50 {np.median(w):6.1f} us, p99 {np.percentile(w, 99):6.1f} us (n={len(w)})")
    print(f"  step without (estimator):   p50 {np.median(wo):6.1f} us, p99 {np.percentile(wo, 99):6.1f} us (n={len(wo)})")
    print(f"  solve_time_s inside (MPC):  p50 {np.median(s):6.1f} us, p99 {np.percentile(s, 99):6.1f} us")
    p50, p99 = c_step()
    print(f"C (examples/c/example.c, rollmpc_mpc_step hot loop, release): p50 {p50:.1f} us, p99 {p99:.1f} us")
    # the figures that carry over to another host: each path over the MPC step inside the FMU,
    # measured in the same run
    ref = np.median(s)
    print("| path | p50 / the MPC step inside the FMU |\n|---|---|")
    for label, v in (("FMPy, step with an MPC sample (fmi2SetReal of 12 inputs, fmi2DoStep, fmi2GetReal of 4 torques)",
                      np.median(w)),
                     ("FMPy, step without an MPC sample (the estimator only)", np.median(wo)),
                     ("inside the FMU: the MPC step (`solve_time_s`), between plant steps", ref),
                     ("C, `rollmpc_mpc_step` in a hot loop (examples/c/example.c, release)", p50)):
        print(f"| {label} | {v / ref:.2f} |")
