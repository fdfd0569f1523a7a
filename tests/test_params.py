"""Parameter dataclasses: the paper's presets, validation naming the field, immutability."""
import dataclasses

import numpy as np
import pytest

import rollmpc


def test_equinox_preset_is_table_1(veh):
    assert (veh.m, veh.m_s, veh.i_z, veh.k_phi, veh.b_phi) == (2270.0, 2060.0, 4690.0, 1.44e5, 4.51e3)
    assert (veh.l_f, veh.l_r, veh.w_f, veh.w_r, veh.h_cg, veh.r_e) == (1.600, 1.577, 1.586, 1.584, 0.747, 0.339)
    assert (veh.t_max, veh.t_min) == (1800.0, -1800.0)
    # docs/theory.md §2 ranges for what the paper leaves open
    assert 740 <= veh.i_xx <= 1160
    assert 0.15 <= veh.h_roll_axis <= 0.35
    assert 1.5e5 <= veh.c_alpha_f <= 2.5e5 and 1.5e5 <= veh.c_alpha_r <= 2.5e5
    assert veh.h_r == pytest.approx(veh.h_cg - veh.h_roll_axis)


def test_tuning_presets_are_table_2():
    s = rollmpc.MpcTuning.paper_simulation()
    assert (s.ts, s.n_p, s.n_c, s.ri_max, s.r_t, s.r1_eps, s.r2_eps, s.t_t, s.t_eps) == (
        0.02, 13, 3, 0.80, 2e-8, 0.4, 3.0, 4e-8, 0.0)
    d = rollmpc.MpcTuning.paper_double_lane_change()
    assert (d.ri_max, d.r_t, d.r1_eps, d.r2_eps, d.t_t, d.t_eps) == (0.65, 2e-8, 0.2, 5.0, 7e-8, 0.0)
    f = rollmpc.MpcTuning.paper_flick()
    assert f.ri_max == 0.60 and f.r2_eps == 5.0


def test_frozen_and_replace(veh):
    with pytest.raises(dataclasses.FrozenInstanceError):
        veh.m = 1.0
    exp = veh.replace(h_cg=0.647)
    assert exp.h_cg == 0.647 and veh.h_cg == 0.747
    assert dataclasses.replace(veh) == veh
    with pytest.raises(TypeError):
        veh.replace(not_a_field=1.0)


@pytest.mark.parametrize("field, value", [
    ("m", -2270.0), ("m", 0.0), ("m_s", 3000.0), ("i_z", -1.0), ("i_xx", -900.0), ("i_xx", float("nan")),
    ("k_phi", 1000.0), ("l_f", 0.0), ("h_roll_axis", 0.9), ("r_e", -0.3), ("c_alpha_f", 0.0),
    ("t_min", 2000.0), ("t_max", float("inf")),
])
def test_bad_vehicle_field_is_named(veh, field, value):
    with pytest.raises(ValueError, match=rf"\b{field}\b"):
        veh.replace(**{field: value})


@pytest.mark.parametrize("field, value", [
    ("n_c", 20), ("n_c", 0), ("n_p", 0), ("ri_max", 0.0), ("ri_max", -0.5), ("ts", 0.0), ("ts", float("nan")),
    ("r_t", 0.0), ("r2_eps", -1.0), ("t_t", -1e-8), ("max_iter", 0), ("min_speed", 0.0),
])
def test_bad_tuning_field_is_named(tune, field, value):
    with pytest.raises(ValueError, match=rf"\b{field}\b"):
        tune.replace(**{field: value})


def test_wrong_types_raise_type_error(veh, tune):
    with pytest.raises(TypeError, match="m"):
        veh.replace(m="heavy")
    with pytest.raises(TypeError, match="n_p"):
        tune.replace(n_p=13.5)


def test_bad_parameter_objects_for_the_core(veh, tune):
    with pytest.raises(TypeError, match="field 'm'"):
        rollmpc.RolloverMpc(object(), tune)
    with pytest.raises(ValueError, match="n_c"):
        # a duck-typed object that skips the dataclass validation still gets checked in Rust
        class T:  # noqa: D401
            pass
        t = T()
        for f in dataclasses.fields(tune):
            setattr(t, f.name, getattr(tune, f.name))
        t.n_c = 99
        rollmpc.RolloverMpc(veh, t)


def test_condensed_qp_bad_input(veh, tune):
    with pytest.raises(ValueError, match="x0 must have 6 elements, got 5"):
        rollmpc.condensed_qp(veh, tune, 20.0, np.zeros(5), 0.0, np.zeros(4), np.zeros(5))
    with pytest.raises(ValueError, match="previous_move"):
        rollmpc.condensed_qp(veh, tune, 20.0, np.zeros(6), 0.0, np.zeros(4), np.zeros(4))
    with pytest.raises(ValueError, match="x0"):
        rollmpc.condensed_qp(veh, tune, 20.0, [0, 0, np.nan, 0, 0, 0], 0.0, np.zeros(4), np.zeros(5))
    with pytest.raises(ValueError, match=r"\bu\b"):
        rollmpc.condensed_qp(veh, tune, -1.0, np.zeros(6), 0.0, np.zeros(4), np.zeros(5))


def test_errors_are_the_documented_classes(veh):
    assert issubclass(rollmpc.ParameterError, ValueError)
    assert issubclass(rollmpc.InputError, ValueError)
    with pytest.raises(rollmpc.ParameterError):
        veh.replace(m=-1.0)
    with pytest.raises(rollmpc.InputError):
        rollmpc.prediction_model(veh, 0.0, 0.0, 0.0, 0.0, 0.02)


def test_parameter_sets_are_the_rust_schema():
    """One schema: each dataclass's fields are rollcore's T::FIELDS (the C structs, the FMU's
    parameters and the bindings' conversion come from that list), in order and of its kind; the
    tunings are made from it (Table 2 required, the options defaulting to the preset); the generic
    conversion reads every field (a bad value of the last one is named) and the presets come back
    whole."""
    from rollmpc import _core
    from rollmpc.params import EstimatorTuning, MpcTuning, VehicleParams
    types = {"real": float, "int": int, "bool": bool}
    for which, cls in (("vehicle", VehicleParams), ("mpc", MpcTuning), ("estimator", EstimatorTuning)):
        schema = _core.fields(which)
        assert [f.name for f in dataclasses.fields(cls)] == [name for name, *_ in schema], which
        for f, (name, kind, unit, group, desc) in zip(dataclasses.fields(cls), schema):
            assert desc and group, name
            assert f.type in (types[kind] if isinstance(kind, str) else str, types.get(kind, str).__name__), name
            assert f.name in (cls.__doc__ or ""), name
    assert VehicleParams(**_core.vehicle_preset("paper_equinox")) == VehicleParams.paper_equinox()
    with pytest.raises(ValueError, match="ri_direct_share"):
        VehicleParams.paper_equinox().replace(ri_direct_share=1.5)
    with pytest.raises(TypeError, match="ri_direct_share"):
        VehicleParams.paper_equinox().replace(ri_direct_share="half")
    # Table 2 is required, an option defaults to the simulation preset
    t2 = {name: getattr(MpcTuning.paper_simulation(), name) for name, _, _, group, _ in _core.fields("mpc") if group == "table2"}
    assert MpcTuning(**t2) == MpcTuning.paper_simulation()
    with pytest.raises(TypeError):
        MpcTuning(**{k: v for k, v in t2.items() if k != "ri_max"})
    kinds = {name: kind for name, kind, *_ in _core.fields("mpc")}
    assert kinds["actuators"][:2] == ("in_wheel_awd", "in_wheel_awd_brakes") and kinds["n_p"] == "int"
    with pytest.raises(ValueError, match="max_iter = -1"):
        MpcTuning.paper_simulation().replace(max_iter=-1)
    with pytest.raises(ValueError, match='actuators = "wings".*"rear_motor"'):
        MpcTuning.paper_simulation().replace(actuators="wings")
    with pytest.raises(TypeError, match="roll_coupling must be a bool"):
        MpcTuning.paper_simulation().replace(roll_coupling="yes")
    with pytest.raises(ValueError, match="disturbance_gain = 1.5"):
        MpcTuning.paper_simulation().replace(disturbance_gain=1.5)
    with pytest.raises(ValueError):
        _core.fields("tyre")


def test_derived_spring_spacing_is_the_presets_and_refuses_a_bad_height(veh):
    """VehicleParams.derived_spring_spacing (rollcore): Table 1's car at its wheel centres gives
    its preset l_s (7 digits); a height that is not a finite number >= 0 is named (TypeError
    for a non-number)."""
    assert veh.derived_spring_spacing() == pytest.approx(veh.l_s, abs=5e-7)
    assert veh.derived_spring_spacing(veh.r_e) == veh.derived_spring_spacing()
    for bad, err in ((float("nan"), ValueError), (-0.1, ValueError), ("0.3", TypeError), (True, TypeError)):
        with pytest.raises(err, match="h_unsprung"):
            veh.derived_spring_spacing(bad)
