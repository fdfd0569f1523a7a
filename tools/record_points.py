"""Records the MPC inputs of every controller step of the controlled 50 mph fishhook (paper
simulation) and the double lane change (experiment), for the Rust benchmarks and compare.py.
Run: python tools/record_points.py   (writes benches/data/*.csv; seed 0, deterministic)"""
from pathlib import Path

import numpy as np

from rollmpc.studies import experiments as ex
from rollmpc.studies.maneuvers import DEG
from rollmpc.plants.ours.params import PlantParams

HERE = Path(__file__).resolve().parent.parent / "benches" / "data"
COLS = "u,v,yaw_rate,roll,roll_rate,steer,drv_fl,drv_fr,drv_rl,drv_rr"


def write(name, run, h_cg, tuning):
    veh = PlantParams.paper_equinox(h_cg).prediction_params()
    header = f"# h_cg={h_cg} l_s={veh.l_s:.9f} tuning={tuning}\n{COLS}"
    np.savetxt(HERE / f"{name}.csv", run.mpc_inputs, delimiter=",", header=header, comments="", fmt="%.12g")
    print(f"{name}: {len(run.mpc_inputs)} steps, peak |RI| {run.key_figures()['peak_abs_ri_true']:.3f}")


if __name__ == "__main__":
    HERE.mkdir(exist_ok=True)
    write("fishhook_50mph", ex.fishhook(50.0, 6.5 * 26.42 * DEG, 1, True), 0.747, "paper_simulation")
    write("dlc_55kmh", ex.double_lane_change(controller=True), 0.647, "paper_double_lane_change")
