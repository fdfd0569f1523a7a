"""tools/yaw_reference.py: what the matrix's yaw-rate loss compares (docs/theory.md §11)."""
from rollmpc.studies import validation as va


def test_the_yaw_rate_reference_is_the_uncontrolled_cars_swing():
    """docs/theory.md §11, "What the yaw-rate loss measures" (tools/yaw_reference.py): in our
    plant's 50 mph fishhook the uncontrolled car's peak yaw rate (0.865 rad/s) comes before its
    first lift, where its path turns at under a third of that (0.239 rad/s); the default loses
    30-45 % of that peak yet turns its path, up to that lift, at no less than 75 % of the
    uncontrolled car's rate (0.314 against 0.392 rad/s)."""
    from yaw_reference import figures
    swa = va.swa_03g("equinox")
    off = va.simulate_cell(va.Cell("equinox", "fishhook", 50, "off", swa))
    t_lift = va.first_lift_s(off)
    assert t_lift is not None
    on = va.simulate_cell(va.Cell("equinox", "fishhook", 50, "default", swa))
    f_off, f_on = figures(off, t_lift), figures(on, t_lift)
    assert f_off["at_s"] < t_lift and f_off["peak_yaw_rate"] > 3.0 * f_off["path_turn_there"], f_off
    assert 0.30 <= 1.0 - f_on["peak_yaw_rate"] / f_off["peak_yaw_rate"] <= 0.45, (f_on, f_off)
    assert f_on["path_turn_peak_to_lift"] >= 0.75 * f_off["path_turn_peak_to_lift"], (f_on, f_off)
    assert f_on["peak_ri"] <= va.RI_MAX
