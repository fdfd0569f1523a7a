import os
import sys

import pytest
from hypothesis import settings

# Property tests draw the same examples on every run (reproducible CI); the search was widened
# while writing them.
settings.register_profile("rollmpc", derandomize=True, deadline=None)
settings.register_profile("search", derandomize=False, deadline=None)   # HYPOTHESIS_PROFILE=search
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "rollmpc"))

sys.path.insert(0, os.path.dirname(__file__))

import rollmpc  # noqa: E402


@pytest.fixture(scope="session")
def veh():
    return rollmpc.VehicleParams.paper_equinox()


@pytest.fixture(scope="session")
def tune():
    return rollmpc.MpcTuning.paper_simulation()
