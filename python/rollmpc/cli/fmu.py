"""The FMU: ``rollmpc fmu``."""
from __future__ import annotations

import json
from pathlib import Path

from rollmpc.cli.common import UserError, _params


def cmd_fmu(args) -> int:
    from rollmpc import fmu
    tables = _params(args, simulates=False)
    if "plant" in tables and "vehicle" not in tables:
        tables["vehicle"] = tables["plant"].prediction_params()
    out = Path(args.out)
    try:
        guid, description, resource = fmu.model_files(tables.get("vehicle"), tables.get("mpc"), tables.get("estimator"))
        fmu.write_fmu(out, description, resource)
    except (ValueError, RuntimeError) as e:
        raise UserError(str(e)) from None
    if args.json:
        print(json.dumps({"fmu": str(out), "guid": guid, "fmi_version": "2.0", "platform": fmu.PLATFORM,
                          "bytes": out.stat().st_size}))
    else:
        print(f"wrote {out} (FMI 2.0 co-simulation, {fmu.PLATFORM}, guid {guid})")
    return 0
