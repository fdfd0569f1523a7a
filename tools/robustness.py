"""Runs the fault campaign and writes docs/robustness.md. Run: python tools/robustness.py"""
from pathlib import Path

from rollmpc.loop.faults import campaign

DOC = Path(__file__).parent.parent / "docs" / "robustness.md"

HEAD = """# Robustness: faults in the closed loop

Every fault of `rollmpc.loop.faults.fault_set` on the controlled 50 mph fishhook (paper simulation,
C.G. 0.747 m; faults from t = 1.0 s, the counter-steer) and on the controlled 55 km/h double lane
change (experiment, C.G. 0.647 m; faults from t = 6.8 s, the second lane change), `rt` sensors, beside the
healthy run. Written by `python tools/robustness.py` (seed 0); asserted by
`tests/test_faults.py`. What the loop does with each fault is in the docstring of
`python/rollmpc/loop/faults.py`.

"degraded" columns: how long the MPC reported status "degraded" (invalid inputs: last valid
adjustment held 100 ms, then none) and how long the estimator ran with a replaced signal.

| maneuver | fault | rolled over | two-inch lift | peak \\|RI\\| | peak roll ° | MPC degraded s | estimator degraded s | MPC statuses |
|---|---|---|---|---|---|---|---|---|
"""

if __name__ == "__main__":
    rows = campaign()
    lines = [HEAD.rstrip("\n")]
    for r in rows:
        lines.append(f"| {r['maneuver']} | {r['fault']} | {'yes' if r['rolled_over'] else 'no'} | "
                     f"{'yes' if r['two_inch_lift'] else 'no'} | {r['peak_abs_ri_true']:.3f} | {r['peak_abs_roll_deg']:.1f} | "
                     f"{r['mpc_degraded_s']:.2f} | {r['estimator_degraded_s']:.2f} | {', '.join(r['mpc_statuses'])} |")
    ok = all(r["torque_finite"] and r["torque_within_limits"] for r in rows)
    lines += ["", ("Every torque command was finite and within the motor limits in every run above."
                   if ok else "SOME TORQUE COMMANDS WERE NOT FINITE OR OUTSIDE THE LIMITS: see the runs."),
              ""]
    DOC.write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
