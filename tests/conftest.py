import os
import sys

import pytest

sys.path.insert(0, os.path.dirname(__file__))

import rollmpc  # noqa: E402


@pytest.fixture(scope="session")
def veh():
    return rollmpc.VehicleParams.paper_equinox()


@pytest.fixture(scope="session")
def tune():
    return rollmpc.MpcTuning.paper_simulation()
