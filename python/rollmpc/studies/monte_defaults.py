"""Shared nominal figures of the robustness studies."""
from rollmpc.studies.maneuvers import DEG

# 6.5 × the nominal plant's SWA_0.3g (26.42°, `rollmpc sism`)
FISHHOOK_AMPLITUDE = 6.5 * 26.42 * DEG
