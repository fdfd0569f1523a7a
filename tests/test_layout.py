"""The package by concept (docs/theory.md §10): the former flat module paths import as the same
module objects at their new places, and the documented top-level names stay."""
import importlib

import rollmpc
from rollmpc._moved import MOVED


def test_former_paths_are_the_modules_at_their_new_places():
    for old, new in MOVED.items():
        assert importlib.import_module(f"rollmpc.{old}") is importlib.import_module(f"rollmpc.{new}"), old
    from rollmpc.maneuvers import Fishhook
    from rollmpc.studies.maneuvers import Fishhook as F2
    assert Fishhook is F2
    from rollmpc.plant_params import PlantParams
    assert PlantParams is rollmpc.PlantParams


def test_top_level_names_stay():
    for name in rollmpc.__all__:
        assert hasattr(rollmpc, name), name
    assert callable(rollmpc.simulate) and rollmpc.RunResult.__module__ == "rollmpc.loop.result"
