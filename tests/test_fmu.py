"""The FMU (rollmpc fmu) checked by FMPy, an FMI importer written elsewhere: its validator, its
low-level API in a loop that our plant closes (the torques equal the Python API's, bit for bit:
the same Rust code compiled twice, no fast-math), fmpy.simulate_fmu with an input table, two
instances in one process, and the FMI error semantics (docs/integration.md)."""
from __future__ import annotations

import math
import zipfile

import numpy as np
import pytest

import rollmpc
from rollmpc import EstimatorTuning, MpcTuning, VehicleParams
from rollmpc.fmu import build_fmu, model_files
from rollmpc.studies.maneuvers import Fishhook
from rollmpc.plants.ours.params import PlantParams
from rollmpc.loop.sensors import SensorParams, Sensors
from cli_helpers import run_cli

fmpy = pytest.importorskip("fmpy")
from fmpy import extract, read_model_description  # noqa: E402
from fmpy.fmi1 import FMICallException  # noqa: E402
from fmpy.fmi2 import FMU2Slave  # noqa: E402

INPUTS = ["u", "v", "yaw_rate", "roll_rate", "a_y", "u_dot", "v_dot", "steer",
          "driver_torque_fl", "driver_torque_fr", "driver_torque_rl", "driver_torque_rr"]
TORQUES = ["torque_fl", "torque_fr", "torque_rl", "torque_rr"]


# one worker for the module (its module-scoped fixtures computed once under pytest -n)
pytestmark = pytest.mark.xdist_group("fmu")


@pytest.fixture(scope="module")
def fmu_path(tmp_path_factory):
    return build_fmu(tmp_path_factory.mktemp("fmu") / "rollmpc.fmu")


class Slave:
    """One FMPy instance of the FMU, with value references by name."""

    def __init__(self, path, name="a", params=None, unzipdir=None):
        self.md = read_model_description(str(path))
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.unzipdir = unzipdir or extract(str(path))
        self.fmu = FMU2Slave(guid=self.md.guid, unzipDirectory=self.unzipdir,
                             modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName=name)
        self.fmu.instantiate()
        self.fmu.setupExperiment(startTime=0.0)
        self.fmu.enterInitializationMode()
        for k, v in (params or {}).items():
            self.fmu.setReal([self.vr[k]], [v])
        self.fmu.exitInitializationMode()
        self.vin = [self.vr[n] for n in INPUTS]
        self.vout = [self.vr[n] for n in TORQUES]

    def step(self, t, h, values):
        self.fmu.setReal(self.vin, list(values))
        self.fmu.doStep(currentCommunicationPoint=t, communicationStepSize=h)
        return self.fmu.getReal(self.vout)

    def get(self, name):
        var = next(v for v in self.md.modelVariables if v.name == name)
        get = self.fmu.getInteger if var.type == "Integer" else self.fmu.getReal
        return get([var.valueReference])[0]

    def close(self):
        self.fmu.terminate()
        self.fmu.freeInstance()


def test_fmpy_validation_finds_no_problem(fmu_path):
    from fmpy.validation import validate_fmu
    assert validate_fmu(str(fmu_path)) == []
    md = read_model_description(str(fmu_path))
    names = {v.name: v for v in md.modelVariables}
    for n in INPUTS:
        assert names[n].causality == "input"
    for n in TORQUES + ["roll_estimate", "ri_predicted", "slack", "solve_time_s", "status"]:
        assert names[n].causality == "output"
    assert names["status"].type == "Integer"
    # every parameter field under its table's name, start value = the preset
    veh, tune, est = VehicleParams.paper_equinox(), MpcTuning.paper_simulation(), EstimatorTuning.paper_simulation()
    for group, obj in (("vehicle", veh), ("mpc", tune), ("estimator", est)):
        for f in obj.__dataclass_fields__:
            var = names[f"{group}.{f}"]
            assert var.causality == "parameter"
            value = getattr(obj, f)
            if isinstance(value, bool):
                assert var.start in ("true", True)  if value else var.start in ("false", False)
            elif isinstance(value, float):
                assert float(var.start) == value, f
            else:
                assert str(var.start) == str(value), f


def test_fmu_is_reproducible(fmu_path, tmp_path):
    again = build_fmu(tmp_path / "again.fmu")
    assert again.read_bytes() == fmu_path.read_bytes()
    other = build_fmu(tmp_path / "other.fmu", vehicle=VehicleParams.paper_equinox().replace(h_cg=0.647))
    assert model_files()[0] != model_files(VehicleParams.paper_equinox().replace(h_cg=0.647))[0]
    with zipfile.ZipFile(other) as z:
        assert "vehicle.h_cg = 0.647" in z.read("resources/rollmpc_parameters.txt").decode()
        assert sorted(z.namelist()) == ["binaries/linux64/rollmpc.so", "modelDescription.xml",
                                        "resources/rollmpc_parameters.txt"]


def _closed_loop(fmu_path, speed_mph=50.0, duration=4.0, dt=0.001, h=0.01):
    """Fishhook on our plant, the FMU closing the loop; beside it the Python API fed the same
    inputs. Returns (max |torque difference| over the run, peak true RI, statuses)."""
    pp = PlantParams.paper_equinox()
    veh = pp.prediction_params()
    man = Fishhook(speed=speed_mph * rollmpc.studies.maneuvers.MPH)
    plant = pp.build(man.speed, dt)
    sensors = Sensors(SensorParams.perfect(), 0)
    slave = Slave(fmu_path, params={f"vehicle.{f}": getattr(veh, f) for f in veh.__dataclass_fields__})
    est = rollmpc.RollEstimator(veh, EstimatorTuning.paper_simulation())
    mpc = rollmpc.RolloverMpc(veh, MpcTuning.paper_simulation())
    every, ts_every = int(round(h / dt)), int(round(0.02 / h))
    truth = plant.truth()
    worst, peak_ri, statuses = 0.0, 0.0, set()
    torque = np.zeros(4)
    for j in range(int(round(duration / h))):
        t = j * h
        imu, gps = sensors.imu(truth), sensors.gps(truth)
        hw, drive = man.inputs(plant.t, dt, truth)
        steer = hw / pp.steering_ratio
        drv = np.full(4, drive)
        values = [gps["u"], gps["v"], imu["yaw_rate"], imu["roll_rate"], imu["a_y"], gps["u_dot"], gps["v_dot"],
                  steer, *drv]
        fmu_torque = np.array(slave.step(t, h, values))
        roll = est.update(h, imu["roll_rate"], imu["a_y"], imu["yaw_rate"], gps["u"], gps["v"], gps["u_dot"],
                          gps["v_dot"], strict=False)
        assert slave.get("roll_estimate") == roll
        assert slave.get("v_hat") == est.v_hat        # the lateral-velocity observer, bit for bit
        if j % ts_every == 0:
            out = mpc.step(gps["u"], gps["v"], imu["yaw_rate"], roll, imu["roll_rate"], steer, drv, strict=False)
            torque = out.torque
            statuses.add(out.status)
            assert slave.get("status") == {"solved": 0, "inactive": 3}.get(out.status, -1), out.status
        worst = max(worst, float(np.max(np.abs(fmu_torque - torque))))
        # the plant at its own step, the FMU's torques held over the communication step
        for k in range(every):
            if k:
                hw, drive = man.inputs(plant.t, dt, truth)
            plant.set_inputs(hw, fmu_torque, (0.0,) * 4)
            plant.step()
            truth = plant.truth()
            peak_ri = max(peak_ri, abs(truth["ri"]))
    slave.close()
    return worst, peak_ri, statuses


@pytest.mark.slow
def test_fmpy_closed_loop_gives_the_python_apis_torques(fmu_path):
    worst, peak_ri, statuses = _closed_loop(fmu_path)
    assert worst == 0.0, f"FMU and Python API differ by {worst} N·m"
    assert "solved" in statuses
    # the FMU-controlled 50 mph fishhook on our plant (uncontrolled it rolls over, RI 1): measured
    # 0.70; 0.80 is RI_max
    assert peak_ri < 0.80, peak_ri


def test_simulate_fmu_with_an_input_table(fmu_path):
    t = np.arange(0.0, 1.0, 0.01)
    dtype = [("time", np.float64)] + [(n, np.float64) for n in INPUTS]
    signals = np.zeros(len(t), dtype=dtype)
    signals["time"] = t
    signals["u"] = 22.0
    signals["yaw_rate"] = np.where(t > 0.2, 0.42, 0.0)
    signals["a_y"] = np.where(t > 0.2, 9.0 + 9.81 * 0.08, 0.0)
    signals["v"] = np.where(t > 0.2, -0.5, 0.0)
    signals["steer"] = np.where(t > 0.2, 0.09, 0.0)
    # the body rolls into the turn (0.05 rad over 0.2 s): a roll rate that stayed bit for bit at 0
    # while a_y stepped would be a stuck gyro, and the estimator would say so (status 4)
    signals["roll_rate"] = np.where((t > 0.2) & (t < 0.4), 0.4 * np.sin(np.pi * (t - 0.2) / 0.2), 0.0)
    res = fmpy.simulate_fmu(str(fmu_path), start_time=0.0, stop_time=0.99, step_size=0.01, input=signals,
                            output=["torque_fl", "torque_fr", "roll_estimate", "ri_predicted", "status"])
    assert len(res) >= 99
    assert set(np.unique(res["status"])) <= {0, 3}
    late = res["time"] > 0.6
    # a hard left turn: the MPC brakes the outer (right) front wheel
    assert np.all(res["torque_fr"][late] < -100.0)
    assert res["roll_estimate"][-1] > 0.03


def test_two_instances_do_not_share_state(fmu_path):
    a, b = Slave(fmu_path, "a"), Slave(fmu_path, "b", unzipdir=None)
    hard = [22.0, -0.5, 0.42, 0.0, 9.0 + 9.81 * 0.08, 0.0, 0.0, 0.09, 0, 0, 0, 0]
    calm = [22.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0, 0, 0, 0]
    ref = Slave(fmu_path, "ref")
    for j in range(60):
        ta = a.step(j * 0.01, 0.01, hard)
        tb = b.step(j * 0.01, 0.01, calm)
        tr = ref.step(j * 0.01, 0.01, hard)
        assert ta == tr, "instance b changed instance a"
    assert min(ta) < -100.0 and max(abs(x) for x in tb) < 1.0
    assert a.get("roll_estimate") > 0.03 and abs(b.get("roll_estimate")) < 1e-9
    for s in (a, b, ref):
        s.close()


def test_fmi_errors_not_crashes(fmu_path):
    md = read_model_description(str(fmu_path))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    unzipdir = extract(str(fmu_path))
    from fmpy.fmi2 import (fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE, fmi2CallbackFunctions,
                           fmi2CallbackLoggerTYPE)
    from fmpy import calloc, free
    messages = []

    def log(env, instance, status, category, message):
        messages.append((status, message.decode()))

    callbacks = fmi2CallbackFunctions()
    callbacks.logger = fmi2CallbackLoggerTYPE(log)
    callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
    callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzipdir, modelIdentifier="rollmpc", instanceName="e")
    fmu.instantiate(callbacks=callbacks)
    # out-of-range parameter: fmi2Error at initialisation, the field named in the log
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.setReal([vr["vehicle.h_cg"]], [-0.2])
    with pytest.raises(FMICallException):
        fmu.exitInitializationMode()
    assert any(st == 3 and "vehicle.h_cg = -0.2" in m for st, m in messages), messages
    fmu.reset()
    # a call in the wrong state: fmi2Error
    with pytest.raises(FMICallException):
        fmu.doStep(currentCommunicationPoint=0.0, communicationStepSize=0.01)
    assert "fmi2DoStep" in messages[-1][1]
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    with pytest.raises(FMICallException):
        fmu.setReal([vr["vehicle.m"]], [2000.0])       # fixed parameter after initialisation
    with pytest.raises(FMICallException):
        fmu.setReal([vr["torque_fl"]], [1.0])          # an output
    with pytest.raises(FMICallException):
        fmu.doStep(currentCommunicationPoint=0.0, communicationStepSize=-0.01)
    # NaN and absurd inputs: fmi2OK, status degraded, finite torques
    fmu.setReal([vr["u"], vr["a_y"]], [22.0, float("nan")])
    fmu.doStep(currentCommunicationPoint=0.0, communicationStepSize=0.01)
    assert fmu.getInteger([vr["status"]]) == [4]
    assert fmu.getInteger([vr["estimator_degraded"]])[0] & 8
    fmu.setReal([vr["a_y"], vr["yaw_rate"]], [0.0, 1e300])
    fmu.doStep(currentCommunicationPoint=0.01, communicationStepSize=0.01)
    fmu.doStep(currentCommunicationPoint=0.02, communicationStepSize=0.01)
    assert fmu.getInteger([vr["status"]]) == [4]
    assert all(math.isfinite(x) for x in fmu.getReal([vr[n] for n in TORQUES]))
    fmu.terminate()
    fmu.freeInstance()


def test_instantiate_checks_the_guid(fmu_path):
    md = read_model_description(str(fmu_path))
    fmu = FMU2Slave(guid="{00000000-0000-0000-0000-000000000000}", unzipDirectory=extract(str(fmu_path)),
                    modelIdentifier="rollmpc", instanceName="g")
    with pytest.raises(Exception):
        fmu.instantiate()
    assert md.guid.startswith("{")


def test_cli_fmu_writes_the_vehicle_files_values(tmp_path):
    veh = VehicleParams.paper_equinox().replace(h_cg=0.7)
    f = tmp_path / "car.toml"
    rollmpc.files.write(f, vehicle=veh, mpc=MpcTuning.paper_simulation().replace(actuators="brakes"))
    out = tmp_path / "car.fmu"
    r = run_cli("fmu", "--out", out, "--vehicle", f, "--json", timeout=120)
    assert r.returncode == 0, r.stderr
    md = read_model_description(str(out))
    starts = {v.name: v.start for v in md.modelVariables}
    assert float(starts["vehicle.h_cg"]) == 0.7
    assert starts["mpc.actuators"] == "brakes"
    bad = run_cli("fmu", "--out", tmp_path / "nowhere" / "x.fmu", timeout=120)
    assert bad.returncode == 2 and "does not exist" in bad.stderr


def test_docs_list_every_variable():
    from pathlib import Path
    from rollmpc.fmu import variable_table
    doc = (Path(__file__).resolve().parents[1] / "docs" / "integration.md").read_text()
    assert variable_table() in doc, "docs/integration.md: regenerate the variable table (see its Variables section)"
    # the parameters the doc states by rule: one per schema field, typed by its kind
    from rollmpc import _core
    rows = [r.split(" | ") for r in variable_table(parameters=True).splitlines() if "| parameter |" in r]
    types = {"real": "Real", "int": "Integer", "bool": "Boolean"}
    want = {f"`{which}.{name}`": types.get(kind, "String") if isinstance(kind, str) else "String"
            for which in ("vehicle", "mpc", "estimator") for name, kind, *_ in _core.fields(which)}
    assert {r[0].lstrip("| "): r[3] for r in rows} == want
