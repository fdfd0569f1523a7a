"""The modules' former flat paths (``rollmpc.maneuvers``, ``rollmpc.plant_params``, …) as aliases of
their places by concept (docs/theory.md §10 lists the package's layout), so that code written
against them keeps importing: ``import rollmpc.maneuvers`` is ``rollmpc.studies.maneuvers``, the
same module object."""
from __future__ import annotations

import importlib
import importlib.abc
import importlib.util

MOVED = {
    "plant": "plants.ours.plant", "plant_params": "plants.ours.params", "tyre": "plants.ours.tyre",
    "simulate": "loop.simulate", "actuators": "loop.actuators", "sensors": "loop.sensors",
    "faults": "loop.faults", "rsc": "loop.rsc",
    "maneuvers": "studies.maneuvers", "experiments": "studies.experiments", "validation": "studies.validation",
    "montecarlo": "studies.montecarlo", "monte_defaults": "studies.monte_defaults", "identify": "studies.identify",
}


class Aliases(importlib.abc.MetaPathFinder, importlib.abc.Loader):
    """Finds ``rollmpc.<former name>`` and loads it as the module at its new place."""

    def find_spec(self, name, path=None, target=None):
        head, _, tail = name.partition(".")
        if head == "rollmpc" and tail in MOVED:
            return importlib.util.spec_from_loader(name, self)
        return None

    def create_module(self, spec):
        return importlib.import_module("rollmpc." + MOVED[spec.name.partition(".")[2]])

    def exec_module(self, module) -> None:
        pass  # the module at its new place is already executed
