"""Parameter files: every parameter set as a TOML table, one file holding any of them.

A file has up to five tables, ``[vehicle]`` (the controller's model, :class:`VehicleParams`),
``[mpc]`` (:class:`MpcTuning`), ``[estimator]`` (:class:`EstimatorTuning`), ``[plant]`` (the
simulated car, :class:`PlantParams`, its tyre as ``[plant.tyre]``) and ``[sensors]``
(:class:`SensorParams`). Keys are the dataclass fields, values SI as everywhere in the package.

A file may name a base, ``base = "paper_equinox"`` (a library name, :mod:`rollmpc.vehicles`, or
a path, relative to the file), and set only what differs: each table it names is the base's table
with its keys replaced (``[plant.tyre]`` key by key too); a table it does not name is the base's
as it is (so ``[plant] h_cg = 0.8`` on ``paper_equinox`` keeps the base's ``[vehicle]``, the
controller's model of the 0.747 m car; name ``[vehicle]`` keys too to change the model). A base
may name its own base. ``write(path, base=..., ...)`` and ``to_toml(path, base=...)`` write only
the differences from a base.

Reading is strict, because a typo in a vehicle file must not silently leave a default in place:
an unknown key, a missing key or a value of the wrong type is an error naming the file, the
table and the key (every missing key at once). Every value round-trips exactly (floats are written with ``repr``'s shortest
exact digits by tomli-w). Reading uses the standard library's ``tomllib`` (``tomli`` before 3.11).
"""
from __future__ import annotations

import dataclasses
import math
import os
import typing

try:
    import tomllib
except ModuleNotFoundError:  # Python < 3.11
    import tomli as tomllib

import tomli_w

TABLES = ("vehicle", "mpc", "estimator", "plant", "sensors")


def _classes() -> dict:
    from rollmpc.params import EstimatorTuning, MpcTuning, VehicleParams
    from rollmpc.plants.ours.params import PlantParams
    from rollmpc.loop.sensors import SensorParams
    return {"vehicle": VehicleParams, "mpc": MpcTuning, "estimator": EstimatorTuning,
            "plant": PlantParams, "sensors": SensorParams}


def table_of(cls) -> str:
    """The table name of a parameter class (``VehicleParams`` → ``"vehicle"``)."""
    for name, c in _classes().items():
        if c is cls:
            return name
    raise TypeError(f"{cls.__name__} has no TOML table")


def to_dict(obj) -> dict:
    """A parameter object as a plain dict (nested dataclasses as sub-dicts)."""
    out = {}
    for f in dataclasses.fields(obj):
        v = getattr(obj, f.name)
        out[f.name] = to_dict(v) if dataclasses.is_dataclass(v) else v
    return out


def _value(where: str, key: str, tp, v):
    if dataclasses.is_dataclass(tp):
        if not isinstance(v, dict):
            raise TypeError(f"{where}: {key} must be a table [{key}], got {v!r}")
        return from_dict(tp, v, f"{where}.{key}")
    if tp is bool:
        if not isinstance(v, bool):
            raise TypeError(f"{where}: {key} must be true or false, got {v!r}")
        return v
    if tp is int:
        if isinstance(v, bool) or not isinstance(v, int):
            raise TypeError(f"{where}: {key} must be an integer, got {v!r}")
        return v
    if tp is float:
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise TypeError(f"{where}: {key} must be a number, got {v!r}")
        return float(v)
    if tp is str:
        if not isinstance(v, str):
            raise TypeError(f"{where}: {key} must be a string, got {v!r}")
        return v
    raise TypeError(f"{where}: {key} has an unsupported type {tp!r}")


def from_dict(cls, data: dict, where: str | None = None):
    """A parameter object from a dict with exactly its fields; errors name ``where`` and the key."""
    where = where or f"[{table_of(cls)}]"
    hints = typing.get_type_hints(cls)
    names = [f.name for f in dataclasses.fields(cls)]
    unknown = [k for k in data if k not in names]
    if unknown:
        raise ValueError(f"{where}: unknown key {unknown[0]!r} (keys: {', '.join(names)})")
    missing = [k for k in names if k not in data]
    if missing:
        keys = ", ".join(repr(k) for k in missing)
        raise ValueError(f"{where}: missing key{'s' if len(missing) > 1 else ''} {keys} (set "
                         f"{'them' if len(missing) > 1 else 'it'}, or name a base the file changes, "
                         f"e.g. base = \"paper_equinox\" before the tables)")
    kw = {k: _value(where, k, hints[k], data[k]) for k in names}
    try:
        return cls(**kw)
    except (ValueError, TypeError) as e:
        raise type(e)(f"{where}: {e}") from None


def _merge(base: dict, over: dict) -> dict:
    """``base`` with ``over``'s keys replaced, sub-tables merged the same way."""
    out = dict(base)
    for k, v in over.items():
        out[k] = _merge(base[k], v) if isinstance(v, dict) and isinstance(base.get(k), dict) else v
    return out


def base_path(base, relative_to=None) -> str:
    """A base's file: a library name (:mod:`rollmpc.vehicles`) or a path (relative to the folder
    ``relative_to``, the naming file's)."""
    from rollmpc import vehicles
    b = os.fspath(base)
    if b in vehicles.names():
        return os.fspath(vehicles.path(b))
    if relative_to is not None and not os.path.isabs(b):
        b = os.path.join(relative_to, b)
    if not os.path.isfile(b):
        raise ValueError(f"base {os.fspath(base)!r} is neither a file nor a library vehicle "
                         f"({', '.join(vehicles.names())})")
    return b


def bases(path) -> list[str]:
    """The chain of bases a file names (its base, that one's base, …), as written (library names
    stay names, so that a caller can tell a library car)."""
    out, seen, path = [], set(), os.fspath(path)
    while True:
        try:
            with open(path, "rb") as fh:
                base = tomllib.load(fh).get("base")
        except (OSError, tomllib.TOMLDecodeError):
            return out
        if not isinstance(base, str) or os.path.realpath(path) in seen:
            return out
        seen.add(os.path.realpath(path))
        out.append(base)
        try:
            path = base_path(base, os.path.dirname(path))
        except ValueError:
            return out


def read(path, _chain: tuple = ()) -> dict:
    """The tables of a parameter file as dicts, merged onto its base's if it names one (only the
    known tables; any other is an error)."""
    path = os.fspath(path)
    try:
        with open(path, "rb") as fh:
            doc = tomllib.load(fh)
    except FileNotFoundError:
        raise ValueError(f"parameter file {path!r} does not exist") from None
    except tomllib.TOMLDecodeError as e:
        raise ValueError(f"{path}: not valid TOML: {e}") from None
    base = doc.pop("base", None)
    other = [k for k in doc if k not in TABLES]
    if other:
        raise ValueError(f"{path}: unknown table or key {other[0]!r} (tables: {', '.join(TABLES)}; "
                         f"and base = \"NAME or PATH\")")
    if base is None:
        return doc
    if not isinstance(base, str):
        raise TypeError(f"{path}: base must be a library name or a path (a string), got {base!r}")
    try:
        bpath = base_path(base, os.path.dirname(path))
    except ValueError as e:
        raise ValueError(f"{path}: {e}") from None
    here = os.path.realpath(path)
    if os.path.realpath(bpath) in _chain + (here,):
        raise ValueError(f"{path}: base {base!r} names this file again (a cycle of bases)")
    return _merge(read(bpath, _chain + (here,)), doc)


def load(cls, path, table: str | None = None):
    """``cls`` from its table in the file at ``path``."""
    table = table or table_of(cls)
    doc = read(path)
    if table not in doc:
        raise ValueError(f"{os.fspath(path)}: no [{table}] table (found: {', '.join(doc) or 'none'})")
    return from_dict(cls, doc[table], f"{os.fspath(path)} [{table}]")


def load_all(path) -> dict:
    """Every table of the file as its parameter object, e.g. ``{"vehicle": VehicleParams(...)}``."""
    classes = _classes()
    return {name: from_dict(classes[name], data, f"{os.fspath(path)} [{name}]")
            for name, data in read(path).items()}


def _check_finite(where: str, d: dict) -> None:
    for k, v in d.items():
        if isinstance(v, dict):
            _check_finite(f"{where}.{k}", v)
        elif isinstance(v, float) and not math.isfinite(v):
            raise ValueError(f"{where}: {k} = {v!r} cannot be written (TOML files hold finite values here)")


def _diff(d: dict, base: dict) -> dict:
    """The keys of ``d`` whose values differ from ``base``'s (sub-tables likewise)."""
    out = {}
    for k, v in d.items():
        if isinstance(v, dict) and isinstance(base.get(k), dict):
            sub = _diff(v, base[k])
            if sub:
                out[k] = sub
        elif k not in base or base[k] != v or type(base[k]) is not type(v):
            out[k] = v
    return out


def write(path, base=None, **tables) -> None:
    """Writes parameter objects as tables of one file, e.g. ``write(p, vehicle=v, mpc=t)``; with
    ``base`` (a library name or a path), the file names it and holds only what differs from it
    (reading it back gives the same objects)."""
    doc = {}
    for name, obj in tables.items():
        if name not in TABLES:
            raise ValueError(f"unknown table {name!r} (tables: {', '.join(TABLES)})")
        if obj is None:
            continue
        if table_of(type(obj)) != name:
            raise TypeError(f"table [{name}] takes a {_classes()[name].__name__}, got {type(obj).__name__}")
        d = to_dict(obj)
        _check_finite(f"[{name}]", d)
        doc[name] = d
    if base is not None:
        bpath = base_path(base)
        bdoc = read(bpath)
        # a library name as it is; a path as seen from the written file's folder, where reading
        # the file back resolves it
        from rollmpc import vehicles
        name = os.fspath(base) if os.fspath(base) in vehicles.names() else \
            os.path.relpath(os.path.abspath(bpath), os.path.dirname(os.path.abspath(os.fspath(path))))
        doc = {"base": name, **{k: _diff(v, bdoc.get(k, {})) for k, v in doc.items()}}
    with open(os.fspath(path), "wb") as fh:
        tomli_w.dump(doc, fh)


def save(obj, path, base=None) -> None:
    """Writes one parameter object as its table (the file holds that table only; with ``base``,
    only its differences from the base's)."""
    write(path, base=base, **{table_of(type(obj)): obj})


class TomlMixin:
    """``from_toml(path)`` / ``to_toml(path)`` for the parameter dataclasses."""

    @classmethod
    def from_toml(cls, path):
        """Reads this class's table (``[vehicle]``, ``[mpc]``, …) from a TOML file; an unknown
        or missing key, or a wrong type, is an error naming it."""
        return load(cls, path)

    def to_toml(self, path, base=None) -> None:
        """Writes this object as its table of a new TOML file (exact round trip); with ``base``
        (a library name or a path) only the keys that differ from the base's table."""
        save(self, path, base=base)
