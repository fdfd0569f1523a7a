"""Parameter files (TOML): exact round trips, strict reading, the shipped vehicle library."""
import dataclasses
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


def test_a_file_names_a_base_and_sets_only_what_differs(tmp_path):
    """`base = "paper_equinox"` and one key: the library car with that key changed, its other
    tables (the controller's model) the base's; a sub-table ([plant.tyre]) merges key by key."""
    f = tmp_path / "tall.toml"
    f.write_text('base = "paper_equinox"\n\n[plant]\nh_cg = 0.8\n\n[plant.tyre]\nmu_y = 1.0\n')
    lib = files.load_all(vehicles.path("paper_equinox"))
    got = files.load_all(f)
    assert got["plant"] == dataclasses.replace(lib["plant"], h_cg=0.8, tyre=dataclasses.replace(lib["plant"].tyre, mu_y=1.0))
    assert got["vehicle"] == lib["vehicle"]
    # a base by path, relative to the naming file, and a chain of bases
    g = tmp_path / "taller.toml"
    g.write_text('base = "tall.toml"\n\n[plant]\nm = 2400.0\n')
    p = PlantParams.from_toml(g)
    assert (p.h_cg, p.m, p.tyre.mu_y) == (0.8, 2400.0, 1.0)


def test_without_a_base_every_missing_key_is_named_at_once(tmp_path):
    f = tmp_path / "one.toml"
    f.write_text("[plant]\nh_cg = 0.8\n")
    with pytest.raises(ValueError) as e:
        PlantParams.from_toml(f)
    msg = str(e.value)
    assert "missing keys 'm', 'm_s', 'i_z'" in msg and "'rollover_limit_deg'" in msg and "base =" in msg
    assert "'h_cg'" not in msg


@pytest.mark.parametrize("text, other, error, match", [
    ('base = "no_such_car"', None, ValueError, "base 'no_such_car' is neither a file nor a library vehicle"),
    ('base = "b.toml"', 'base = "a.toml"\n', ValueError, "cycle of bases"),
    ("base = 3", None, TypeError, "base must be a library name or a path"),
])
def test_bad_bases_are_named(tmp_path, text, other, error, match):
    f = tmp_path / "a.toml"
    f.write_text(text + "\n[vehicle]\nh_cg = 0.7\n")
    if other is not None:
        (tmp_path / "b.toml").write_text(other)
    with pytest.raises(error, match=match):
        VehicleParams.from_toml(f)


def test_to_toml_writes_the_difference_from_a_base(tmp_path, monkeypatch):
    veh = files.load_all(vehicles.path("commonroad_bmw_320i"))["vehicle"]
    mine = dataclasses.replace(veh, h_cg=veh.h_cg + 0.05, k_phi=5.0e4)
    f = tmp_path / "mine.toml"
    mine.to_toml(f, base="commonroad_bmw_320i")
    text = f.read_text()
    assert 'base = "commonroad_bmw_320i"' in text
    assert sorted(files.read(f)["vehicle"]) == sorted(files.to_dict(veh))   # merged back in full
    body = text.split("[vehicle]", 1)[1]
    assert sorted(ln.split(" =")[0] for ln in body.strip().splitlines()) == ["h_cg", "k_phi"]
    assert VehicleParams.from_toml(f) == mine
    # a plant with a changed tyre: only that key of [plant.tyre]
    pp = PlantParams.paper_equinox()
    pp2 = dataclasses.replace(pp, tyre=dataclasses.replace(pp.tyre, mu_y=1.0))
    pp2.to_toml(f, base="paper_equinox")
    assert "[plant.tyre]\nmu_y = 1.0" in f.read_text() and PlantParams.from_toml(f) == pp2
    # a base by path, the file written into another folder: read back, it finds its base
    monkeypatch.chdir(tmp_path)
    (tmp_path / "sub").mkdir()
    g = tmp_path / "sub" / "taller.toml"
    dataclasses.replace(pp2, h_cg=0.8).to_toml(g, base=f.name)   # relative to here, not to sub/
    assert 'base = "../mine.toml"' in g.read_text()
    assert PlantParams.from_toml(g) == dataclasses.replace(pp2, h_cg=0.8)
