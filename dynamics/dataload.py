"""Result dataclasses back from their JSON form (``to_dict()``), guided by the type hints:
nested dataclasses, lists, dicts and optionals are rebuilt; unknown keys are ignored (results
written by a newer version still load)."""

from __future__ import annotations

import dataclasses
import types
import typing
from typing import Any, TypeVar

__all__ = ["from_dict"]

T = TypeVar("T")


def _build(tp: Any, value: Any) -> Any:
    if value is None:
        return None
    origin = typing.get_origin(tp)
    if origin in (typing.Union, types.UnionType):
        for arg in typing.get_args(tp):
            if arg is type(None):
                continue
            if dataclasses.is_dataclass(arg) and not isinstance(value, dict):
                continue
            try:
                return _build(arg, value)
            except (TypeError, ValueError):
                continue
        return value
    if dataclasses.is_dataclass(tp) and isinstance(tp, type):
        return from_dict(tp, value)
    if origin in (list, tuple) and isinstance(value, list):
        args = typing.get_args(tp)
        item = args[0] if args else Any
        out = [_build(item, v) for v in value]
        return tuple(out) if origin is tuple else out
    if origin is dict and isinstance(value, dict):
        args = typing.get_args(tp)
        item = args[1] if len(args) == 2 else Any
        return {k: _build(item, v) for k, v in value.items()}
    return value


def from_dict(cls: type[T], data: dict) -> T:
    """An instance of dataclass ``cls`` from its JSON form (fields missing there keep their
    defaults)."""
    hints = typing.get_type_hints(cls)
    kw = {}
    for f in dataclasses.fields(cls):  # type: ignore[arg-type]
        if f.name in data:
            kw[f.name] = _build(hints[f.name], data[f.name])
    return cls(**kw)
