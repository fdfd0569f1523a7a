"""The controller as an FMI 2.0 co-simulation FMU (docs/integration.md).

:func:`build_fmu` writes ``modelDescription.xml``, ``binaries/linux64/rollmpc.so`` (the Rust
core's C library, carried inside the extension: no compiler, no network) and
``resources/rollmpc_parameters.txt`` (the start values the binary reads at instantiation). The
model description and the start-value file come from one variable table in Rust
(``crates/rollmpc-ffi/src/table.rs``). The archive is reproducible: the same parameters give the
same bytes (fixed member dates and order).
"""
from __future__ import annotations

import os
import platform
import sys
import zipfile
from pathlib import Path

from rollmpc import _core
from rollmpc.params import EstimatorTuning, MpcTuning, VehicleParams

#: FMI 2.0's platform folder for the binary this extension carries.
PLATFORM = "linux64"
_DATE = (1980, 1, 1, 0, 0, 0)


def _check_platform() -> None:
    if not (sys.platform.startswith("linux") and platform.machine() in ("x86_64", "AMD64")):
        raise RuntimeError(f"the FMU's binary is built for linux64 (x86_64); this is {sys.platform} "
                           f"{platform.machine()}, which FMI 2.0 names no platform folder for here")


def model_files(vehicle: VehicleParams | None = None, mpc: MpcTuning | None = None,
                estimator: EstimatorTuning | None = None) -> tuple[str, str, str]:
    """(guid, modelDescription.xml text, start-value file text) for these parameters (default:
    the paper's simulation presets). Bad parameters raise ValueError naming the field."""
    return _core.fmu_files(vehicle or VehicleParams.paper_equinox(), mpc or MpcTuning.paper_simulation(),
                           estimator or EstimatorTuning.paper_simulation())


def build_fmu(path, vehicle: VehicleParams | None = None, mpc: MpcTuning | None = None,
              estimator: EstimatorTuning | None = None) -> Path:
    """Writes the FMU to ``path`` (the folder must exist) and returns the path."""
    _, description, resource = model_files(vehicle, mpc, estimator)
    return write_fmu(path, description, resource)


def write_fmu(path, description: str, resource: str) -> Path:
    """Writes the FMU of :func:`model_files`'s model description and start values to ``path``."""
    _check_platform()
    path = Path(path)
    if not path.parent.is_dir():
        raise ValueError(f"out: folder {str(path.parent)!r} does not exist")
    members = [
        ("modelDescription.xml", description.encode(), 0o644),
        (f"binaries/{PLATFORM}/rollmpc.so", _core.fmu_binary(), 0o755),
        ("resources/rollmpc_parameters.txt", resource.encode(), 0o644),
    ]
    tmp = path.with_name(path.name + ".part")
    with zipfile.ZipFile(tmp, "w", compression=zipfile.ZIP_DEFLATED) as z:
        for name, data, mode in members:
            info = zipfile.ZipInfo(name, date_time=_DATE)
            info.external_attr = (0o100000 | mode) << 16
            info.compress_type = zipfile.ZIP_DEFLATED
            z.writestr(info, data)
    os.replace(tmp, path)
    return path


def variable_table(parameters: bool = False) -> str:
    """The FMU's variables as a Markdown table: name, causality, variability, type, unit, start
    (the paper's presets), description. Without ``parameters`` the inputs and outputs only, the
    table of docs/integration.md (a test keeps the doc current); the parameters are one per field
    of the three schemas (``_core.fields``), so the doc states the rule and this lists them."""
    import xml.etree.ElementTree as ET
    _, description, _ = model_files()
    rows = ["| name | causality | variability | type | unit | start | description |",
            "|---|---|---|---|---|---|---|"]
    for sv in ET.fromstring(description).find("ModelVariables"):
        if sv.get("causality") == "parameter" and not parameters:
            continue
        typed = sv[0]
        rows.append(f"| `{sv.get('name')}` | {sv.get('causality')} | {sv.get('variability')} | {typed.tag} | "
                    f"{typed.get('unit', '')} | {typed.get('start', '')} | {sv.get('description')} |")
    return "\n".join(rows) + "\n"
