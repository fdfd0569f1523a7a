"""Parameter files (TOML): exact round trips, strict reading, the shipped vehicle library."""
import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import rollmpc
from rollmpc import files, vehicles
from rollmpc import EstimatorTuning, MpcTuning, PlantParams, SensorParams, VehicleParams

PRESETS = [VehicleParams.paper_equinox(), MpcTuning.paper_simulation(), MpcTuning.paper_flick(),
           EstimatorTuning.paper_experiment(), PlantParams.paper_equinox(0.647), SensorParams.consumer()]


@pytest.mark.parametrize("obj", PRESETS, ids=lambda o: type(o).__name__)
def test_every_parameter_set_round_trips_exactly(obj, tmp_path):
    p = tmp_path / "x.toml"
    obj.to_toml(p)
    back = type(obj).from_toml(p)
    assert back == obj
    assert f"[{files.table_of(type(obj))}]" in p.read_text()


@settings(max_examples=30, deadline=None, derandomize=True)
@given(m=st.floats(1000.0, 3000.0), h=st.floats(0.4, 0.9), chi=st.floats(0.3, 0.7))
def test_floats_round_trip_bit_for_bit(tmp_path_factory, m, h, chi):
    v = VehicleParams.paper_equinox().replace(m=m, m_s=0.9 * m, h_cg=h, chi_front=chi, k_phi=2e5)
    p = tmp_path_factory.mktemp("rt") / "v.toml"
    v.to_toml(p)
    back = VehicleParams.from_toml(p)
    assert [math.copysign(1, x) * abs(x) for x in (back.m, back.h_cg, back.chi_front)] == [v.m, v.h_cg, v.chi_front]
    assert back == v


def test_one_file_holds_several_tables(tmp_path):
    p = tmp_path / "car.toml"
    v, t, pl = VehicleParams.paper_equinox(), MpcTuning.paper_double_lane_change(), PlantParams.paper_equinox()
    files.write(p, vehicle=v, mpc=t, plant=pl)
    assert VehicleParams.from_toml(p) == v and MpcTuning.from_toml(p) == t and PlantParams.from_toml(p) == pl
    assert set(files.load_all(p)) == {"vehicle", "mpc", "plant"}
    with pytest.raises(ValueError, match=r"no \[sensors\] table"):
        SensorParams.from_toml(p)


def _vehicle_file(tmp_path, text):
    p = tmp_path / "v.toml"
    VehicleParams.paper_equinox().to_toml(p)
    p.write_text(text(p.read_text()))
    return p


def test_an_unknown_key_is_named(tmp_path):
    p = _vehicle_file(tmp_path, lambda s: s.replace("m_s =", "m_sprung ="))
    with pytest.raises(ValueError, match="unknown key 'm_sprung'"):
        VehicleParams.from_toml(p)


def test_a_missing_key_is_named(tmp_path):
    p = _vehicle_file(tmp_path, lambda s: "\n".join(l for l in s.splitlines() if not l.startswith("k_phi")))
    with pytest.raises(ValueError, match="missing key 'k_phi'"):
        VehicleParams.from_toml(p)


def test_a_wrong_type_is_named(tmp_path):
    p = _vehicle_file(tmp_path, lambda s: s.replace("m = 2270.0", 'm = "heavy"'))
    with pytest.raises(TypeError, match="m must be a number, got 'heavy'"):
        VehicleParams.from_toml(p)
    p = tmp_path / "t.toml"
    MpcTuning.paper_simulation().to_toml(p)
    p.write_text(p.read_text().replace("n_p = 13", "n_p = 13.5"))
    with pytest.raises(TypeError, match="n_p must be an integer"):
        MpcTuning.from_toml(p)


def test_an_out_of_range_value_names_the_file_and_the_field(tmp_path):
    p = _vehicle_file(tmp_path, lambda s: s.replace("m = 2270.0", "m = -5.0"))
    with pytest.raises(ValueError, match=r"v\.toml \[vehicle\].*\bm\b"):
        VehicleParams.from_toml(p)


def test_an_unknown_table_and_bad_toml_are_errors(tmp_path):
    p = tmp_path / "x.toml"
    p.write_text("[vehicel]\nm = 1.0\n")
    with pytest.raises(ValueError, match="unknown table or key 'vehicel'"):
        VehicleParams.from_toml(p)
    p.write_text("[vehicle\n")
    with pytest.raises(ValueError, match="not valid TOML"):
        VehicleParams.from_toml(p)
    with pytest.raises(ValueError, match="does not exist"):
        VehicleParams.from_toml(tmp_path / "nope.toml")


def test_a_non_finite_value_is_not_written(tmp_path):
    # TOML could hold nan, but no parameter may be nan: refuse to write what cannot be read back
    sp = SensorParams.rt()
    object.__setattr__(sp, "accel_noise", float("nan"))
    with pytest.raises(ValueError, match="accel_noise"):
        sp.to_toml(tmp_path / "s.toml")


@pytest.mark.parametrize("name", vehicles.names())
def test_the_shipped_library_is_current_and_loads(name):
    pytest.importorskip("vehiclemodels")
    assert vehicles.path(name).read_text() == vehicles.contents(name)
    v = VehicleParams.from_toml(vehicles.path(name))
    assert v.m > 0
    text = vehicles.path(name).read_text()
    assert text.startswith("# ")          # each file says where its numbers come from


def test_the_library_equinox_is_the_preset():
    # the file holds the model derived from the plant; the preset is that rounded to 7 digits
    lib, preset = VehicleParams.from_toml(vehicles.path("paper_equinox")), VehicleParams.paper_equinox()
    for k in files.to_dict(preset):
        assert getattr(lib, k) == pytest.approx(getattr(preset, k), rel=1e-6), k
    assert PlantParams.from_toml(vehicles.path("paper_equinox")) == PlantParams.paper_equinox()
    with pytest.raises(ValueError, match="unknown vehicle 'beetle'"):
        vehicles.path("beetle")


def test_the_commonroad_files_match_the_adapter():
    pytest.importorskip("vehiclemodels")
    from rollmpc.plants.commonroad import CommonRoadVehicle
    assert VehicleParams.from_toml(vehicles.path("commonroad_vw_vanagon")) == CommonRoadVehicle(3).prediction_params()
