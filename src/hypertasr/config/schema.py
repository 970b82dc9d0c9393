"""The schema engine: build a frozen section dataclass from plain data, one way.

``from_dict(cls, data, key)`` rejects unknown keys, coerces each value to its
field's type, then calls the section's ``validate(key)``.  Every error is a
:class:`ParamsError` that names the full key of the offending value
(``progress_encoder.train.lr``), because ``key`` is the section's place in the
params file and every check is written against it.  Sections are leaves of
the package graph: this module imports nothing else of hypertasr but errors.
"""

from __future__ import annotations

import dataclasses
import types
import typing
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any, TypeVar

import yaml

from hypertasr.errors import InputError

T = TypeVar("T")


class ParamsError(InputError, ValueError):
    """A params file that does not fit the schema.  The message names the key."""


def check(cond: bool, key: str, msg: str) -> None:
    """Raise ParamsError("params key '<key>': <msg>") unless ``cond``."""
    if not cond:
        raise ParamsError(f"params key '{key}': {msg}")


def join(key: str, name: str) -> str:
    """``key.name``, or ``name`` at the root."""
    return f"{key}.{name}" if key else name


def checker(key: str) -> Callable[[bool, str, str], None]:
    """``check`` for the fields of the section at ``key``: ``c(cond, "lr", msg)`` names ``<key>.lr``."""
    return lambda cond, name, msg: check(cond, join(key, name), msg)


def _coerce(value: Any, tp: Any, key: str) -> Any:
    origin = typing.get_origin(tp)
    if dataclasses.is_dataclass(tp):
        check(isinstance(value, Mapping), key, f"must be a mapping, got {type(value).__name__}")
        return from_dict(tp, value, key)
    if origin is tuple:
        check(isinstance(value, (list, tuple)), key, f"must be a list, got {type(value).__name__}")
        (item_tp, _ellipsis) = typing.get_args(tp)
        return tuple(_coerce(v, item_tp, f"{key}[{i}]") for i, v in enumerate(value))
    if origin in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        if value is None:
            return None
        return _coerce(value, args[0], key)
    if tp is float:
        check(isinstance(value, (int, float)) and not isinstance(value, bool), key,
              f"must be a number, got {value!r}")
        return float(value)
    if tp is int:
        check(isinstance(value, int) and not isinstance(value, bool), key, f"must be an integer, got {value!r}")
        return value
    if tp is bool:
        check(isinstance(value, bool), key, f"must be true or false, got {value!r}")
        return value
    if tp is str:
        check(isinstance(value, str), key, f"must be a string, got {value!r}")
        return value
    if origin is dict:
        check(isinstance(value, Mapping), key, f"must be a mapping, got {type(value).__name__}")
        _k_tp, v_tp = typing.get_args(tp)
        return {k: _coerce(v if v is not None else {}, v_tp, f"{key}.{k}") for k, v in value.items()}
    return value


def from_dict(cls: type[T], data: Mapping[str, Any], key: str = "", validate: bool = True) -> T:
    """Build section ``cls`` from ``data`` sitting at ``key``; unknown keys and bad values raise
    ParamsError naming the full key.  Nested sections are always validated; ``validate=False``
    leaves ``cls``'s own ``validate(key)`` to the caller."""
    hints = typing.get_type_hints(cls)
    names = {f.name for f in dataclasses.fields(cls)}
    for k in data:
        check(k in names, join(key, str(k)), f"unknown key; known keys here: {', '.join(sorted(names))}")
    kwargs = {f.name: _coerce(data[f.name], hints[f.name], join(key, f.name))
              for f in dataclasses.fields(cls) if f.name in data}
    obj = cls(**kwargs)
    if validate and hasattr(obj, "validate"):
        obj.validate(key)
    return obj


def to_dict(obj: Any) -> Any:
    """Plain-data view of a params dataclass (tuples become lists), for writing YAML/JSON."""
    if dataclasses.is_dataclass(obj):
        return {f.name: to_dict(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
    if isinstance(obj, (list, tuple)):
        return [to_dict(v) for v in obj]
    if isinstance(obj, dict):
        return {k: to_dict(v) for k, v in obj.items()}
    return obj


def read_yaml(path: str | Path) -> Mapping[str, Any]:
    """The mapping in a params file; a missing file or invalid YAML is a ParamsError naming it."""
    path = Path(path)
    if not path.is_file():
        raise ParamsError(f"params file '{path}' does not exist")
    try:
        data = yaml.safe_load(path.read_text()) or {}
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f": line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
        problem = getattr(exc, "problem", None)
        raise ParamsError(f"params file '{path}' is not valid YAML{where}" + (f" ({problem})" if problem else "")) from None
    check(isinstance(data, Mapping), "<root>", "params file must be a mapping")
    return data
