import os
import sys

import pytest
from hypothesis import settings

# Property tests draw the same examples on every run (reproducible CI); the search was widened
# while writing them.
settings.register_profile("rollmpc", derandomize=True, deadline=None)
settings.register_profile("search", derandomize=False, deadline=None)   # HYPOTHESIS_PROFILE=search
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "rollmpc"))

# the tests' helpers, and the tools and benches whose printed figures the docs quote (each a
# folder of scripts, not a package)
_HERE = os.path.dirname(os.path.abspath(__file__))
sys.path[:0] = [_HERE] + [os.path.join(os.path.dirname(_HERE), d) for d in ("tools", "benches")]

import rollmpc  # noqa: E402


@pytest.fixture(scope="session")
def veh():
    return rollmpc.VehicleParams.paper_equinox()


@pytest.fixture(scope="session")
def tune():
    return rollmpc.MpcTuning.paper_simulation()
