"""The figures several tests share, each stated once and pinned by tests/test_readme_figures.py
against a run (and against README.md, which states them)."""
import math

# SWA_0.3g of our plant at 50 mph [deg]: `rollmpc sism --json` (both directions, symmetric plant)
SWA_03G_DEG = 26.42
# the NHTSA fishhook's handwheel amplitude, 6.5 × SWA_0.3g [deg] and [rad]
FISHHOOK_SWA_DEG = 6.5 * SWA_03G_DEG
FISHHOOK_AMPLITUDE = math.radians(FISHHOOK_SWA_DEG)
