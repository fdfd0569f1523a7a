"""Parameter files: every parameter set as a TOML table, one file holding any of them.

A file has up to five tables, ``[vehicle]`` (the controller's model, :class:`VehicleParams`),
``[mpc]`` (:class:`MpcTuning`), ``[estimator]`` (:class:`EstimatorTuning`), ``[plant]`` (the
simulated car, :class:`PlantParams`, its tyre as ``[plant.tyre]``) and ``[sensors]``
(:class:`SensorParams`). Keys are the dataclass fields, values SI as everywhere in the package.

Reading is strict, because a typo in a vehicle file must not silently leave a default in place:
an unknown key, a missing key or a value of the wrong type is an error naming the file, the
table and the key. Every value round-trips exactly (floats are written with ``repr``'s shortest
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
    from .params import EstimatorTuning, MpcTuning, VehicleParams
    from .plant_params import PlantParams
    from .sensors import SensorParams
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
        raise ValueError(f"{where}: missing key {missing[0]!r}")
    kw = {k: _value(where, k, hints[k], data[k]) for k in names}
    try:
        return cls(**kw)
    except (ValueError, TypeError) as e:
        raise type(e)(f"{where}: {e}") from None


def read(path) -> dict:
    """The tables of a parameter file as dicts (only the known tables; any other is an error)."""
    path = os.fspath(path)
    try:
        with open(path, "rb") as fh:
            doc = tomllib.load(fh)
    except FileNotFoundError:
        raise ValueError(f"parameter file {path!r} does not exist") from None
    except tomllib.TOMLDecodeError as e:
        raise ValueError(f"{path}: not valid TOML: {e}") from None
    other = [k for k in doc if k not in TABLES]
    if other:
        raise ValueError(f"{path}: unknown table or key {other[0]!r} (tables: {', '.join(TABLES)})")
    return doc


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


def write(path, **tables) -> None:
    """Writes parameter objects as tables of one file, e.g. ``write(p, vehicle=v, mpc=t)``."""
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
    with open(os.fspath(path), "wb") as fh:
        tomli_w.dump(doc, fh)


def save(obj, path) -> None:
    """Writes one parameter object as its table (the file holds that table only)."""
    write(path, **{table_of(type(obj)): obj})


class TomlMixin:
    """``from_toml(path)`` / ``to_toml(path)`` for the parameter dataclasses."""

    @classmethod
    def from_toml(cls, path):
        """Reads this class's table (``[vehicle]``, ``[mpc]``, …) from a TOML file; an unknown
        or missing key, or a wrong type, is an error naming it."""
        return load(cls, path)

    def to_toml(self, path) -> None:
        """Writes this object as its table of a new TOML file (exact round trip)."""
        save(self, path)
