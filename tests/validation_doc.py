"""docs/validation.md read back: its summary table and its cells, as printed (strings keep the
printed precision)."""
from __future__ import annotations

import re
from pathlib import Path

DOC = Path(__file__).resolve().parent.parent / "docs" / "validation.md"
CELL_COLS = ["maneuver", "mph", "controller", "peak RI", "RI_max − RI", "2-inch lift", "lifted s", "peak roll °",
             "peak β °", "yaw-rate loss", "to the lift", "path dev. m", "exit mph", "ended", "pass", "RI − linear",
             "estimate RMS / max °"]


def _cells(line: str) -> list[str]:
    return [c.strip() for c in line.strip().strip("|").split("|")]


def summary_table(text: str | None = None) -> dict[str, dict[str, str]]:
    """The per-controller summary: controller label → column → printed value."""
    lines = (text or DOC.read_text()).splitlines()
    i = next(k for k, ln in enumerate(lines) if ln.startswith("| controller | cells | failed"))
    head = _cells(lines[i])
    out = {}
    for ln in lines[i + 2:]:
        if not ln.startswith("|"):
            break
        row = dict(zip(head, _cells(ln)))
        out[row["controller"]] = row
    return out


def cell_rows(text: str | None = None) -> list[dict[str, str]]:
    """Every cell row, with its plant (the section it is under)."""
    rows, plant = [], None
    for ln in (text or DOC.read_text()).splitlines():
        m = re.match(r"^## (\S+) \(SWA_0\.3g", ln)
        if m:
            plant = m.group(1)
            continue
        if plant and ln.startswith("|") and not ln.startswith("| maneuver") and not ln.startswith("|---"):
            c = _cells(ln)
            if len(c) == len(CELL_COLS):
                rows.append({"plant": plant, **dict(zip(CELL_COLS, c))})
    return rows


def off_lifts(rows: list[dict[str, str]]) -> set[tuple[str, str, str]]:
    """The cells (plant, maneuver, mph) where the uncontrolled car lifts a wheel."""
    return {(r["plant"], r["maneuver"], r["mph"]) for r in rows if r["controller"] == "off" and float(r["lifted s"]) > 0}


def witness_table(text: str | None = None) -> dict[str, list[str]]:
    """The table "The same figures for each witness": controller label → its printed cells after
    the label (five per family: cells, peak RI median (min–max), within ± 0.10, yaw-rate loss
    median, better than rsc)."""
    lines = (text or DOC.read_text()).splitlines()
    i = next(k for k, ln in enumerate(lines) if ln.startswith("| controller | our plant's variants: cells"))
    out = {}
    for ln in lines[i + 2:]:
        if not ln.startswith("|"):
            break
        c = _cells(ln)
        out[c[0]] = c[1:]
    return out


def close(value: float, printed: str) -> bool:
    """`value` rounds to `printed` (half a unit of its last digit; "+0.097" and "-0.117" too)."""
    printed = printed.strip().rstrip("%").strip()
    decimals = len(printed.split(".")[1]) if "." in printed else 0
    return abs(value - float(printed)) <= 0.5 * 10.0**-decimals + 1e-9


def fitted_fields(plant: str, text: str | None = None) -> dict[str, float]:
    """The fitted model of ``plant`` as the matrix's table prints it (derived → fitted, 4
    significant digits): field → fitted value, the held fields left out."""
    lines = (text or DOC.read_text()).splitlines()
    i = next(k for k, ln in enumerate(lines) if ln.startswith("| plant | c_alpha_f"))
    head = _cells(lines[i])
    for ln in lines[i + 2:]:
        row = dict(zip(head, _cells(ln)))
        if row.get("plant") == plant:
            return {k: float(v.split("→")[1]) for k, v in row.items() if "→" in v}
    raise KeyError(plant)
