"""Typed tables: frozen dataclasses built from TOML tables, and back.

A dataclass's field annotations are its schema: ``float``, ``int``, ``bool``,
``str``, ``Literal[...]``, fixed tuples ``tuple[float, float]``, variadic
tuples ``tuple[X, ...]``, nested dataclasses, and ``X | None``. Every error is
one line naming the key path (``uav.r_min: must be > 0, got -3``): unknown
keys, missing keys and wrong types here, ranges by the dataclass's own
``__post_init__`` (its message gets the path prefixed).

TOML has no null, so an optional field is ``None`` when it is absent and its
default is ``None``, or when it is given as the string ``"none"``.
"""
from __future__ import annotations

import dataclasses
import math
import types
import typing
from collections.abc import Callable, Collection, Mapping
from typing import Any

NONE_WORD = "none"
INT_LIMIT = 2**63
"""Integers must lie in ``(-INT_LIMIT, INT_LIMIT)``: every integer of a table becomes a C integer somewhere."""


def join(path: str, key: str | int) -> str:
    """``join("uav", "r_min") == "uav.r_min"``, ``join("uav", 0) == "uav[0]"``."""
    if isinstance(key, int):
        return f"{path}[{key}]"
    return f"{path}.{key}" if path else key


def _describe(value: Any) -> str:
    return f"{type(value).__name__} {value!r}"


def coerce(value: Any, annotation: Any, path: str) -> Any:
    """Check ``value`` (as parsed from TOML) against ``annotation``; returns the typed value."""
    origin, args = typing.get_origin(annotation), typing.get_args(annotation)
    if origin in (typing.Union, types.UnionType):
        inner = [a for a in args if a is not type(None)]
        if len(inner) != 1:
            raise TypeError(f"{path}: unsupported annotation {annotation!r}")
        if type(None) in args and value == NONE_WORD:
            return None
        return coerce(value, inner[0], path)
    if origin is typing.Literal:
        if value not in args:
            raise ValueError(f"{path}: must be one of {', '.join(map(repr, args))}, got {value!r}")
        return value
    if origin is tuple:
        if not isinstance(value, list):
            raise ValueError(f"{path}: must be an array, got {_describe(value)}")
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(coerce(v, args[0], join(path, i)) for i, v in enumerate(value))
        if len(value) != len(args):
            raise ValueError(f"{path}: must be an array of {len(args)} entries, got {len(value)}")
        return tuple(coerce(v, a, join(path, i)) for i, (v, a) in enumerate(zip(value, args)))
    if isinstance(annotation, type) and dataclasses.is_dataclass(annotation):
        return build(annotation, value, path)
    if annotation is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ValueError(f"{path}: must be a number, got {_describe(value)}")
        try:
            number = float(value)
        except OverflowError:
            raise ValueError(f"{path}: must be a finite number, got an integer of {len(str(abs(value)))} "
                             "digits") from None
        if not math.isfinite(number):
            raise ValueError(f"{path}: must be a finite number, got {value!r}")
        return number
    if annotation is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ValueError(f"{path}: must be an integer, got {_describe(value)}")
        if not -INT_LIMIT < value < INT_LIMIT:
            raise ValueError(f"{path}: must be an integer of magnitude below 2**63, got one of {len(str(abs(value)))} "
                             "digits")
        return value
    if annotation in (bool, str):
        if not isinstance(value, annotation):
            raise ValueError(f"{path}: must be a {annotation.__name__}, got {_describe(value)}")
        return value
    raise TypeError(f"{path}: unsupported annotation {annotation!r}")


def _prefixed(path: str, message: str, names: Collection[str]) -> str:
    """Put ``path`` in front of a dataclass's own one-line error."""
    head, sep, rest = message.partition(":")
    field = head.split(".")[-1].split("[")[0]
    if sep and field in names:
        return f"{join(path, head.split('.')[-1])}:{rest}"
    return f"{path}: {message}" if path else message


def build(cls: type, table: Any, path: str, *, ignore: Collection[str] = (),
          custom: Mapping[str, Callable[[Any, str], Any]] | None = None,
          extra: Mapping[str, Any] | None = None) -> Any:
    """Construct dataclass ``cls`` from a TOML table.

    Parameters
    ----------
    cls : type
        A dataclass whose annotations are the schema.
    table : dict
        The parsed TOML table.
    path : str
        Key path of ``table``, for messages (``""`` at the top level).
    ignore : collection of str
        Keys of ``table`` the caller handles; listed as allowed in messages.
    custom : mapping, optional
        ``field -> parse(value, path)`` for fields the annotations cannot describe.
    extra : mapping, optional
        Further constructor arguments, already typed (not read from ``table``).
    """
    if not isinstance(table, dict):
        raise ValueError(f"{path}: must be a table, got {_describe(table)}")
    custom, extra = custom or {}, extra or {}
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls) if f.init and f.name not in extra}
    for key in table:
        if key not in fields and key not in ignore:
            allowed = ", ".join(sorted({*fields, *ignore}))
            raise ValueError(f"{join(path, key)}: unknown key (allowed: {allowed})")
    kwargs = dict(extra)
    for name, f in fields.items():
        if name not in table:
            if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
                raise ValueError(f"{join(path, name)}: required key missing")
            continue
        parse = custom.get(name)
        value = table[name]
        kwargs[name] = parse(value, join(path, name)) if parse else coerce(value, hints[name], join(path, name))
    try:
        return cls(**kwargs)
    except ValueError as exc:
        raise ValueError(_prefixed(path, str(exc), hints)) from None


def _default(f: dataclasses.Field) -> Any:
    if f.default is not dataclasses.MISSING:
        return f.default
    if f.default_factory is not dataclasses.MISSING:
        return f.default_factory()
    return dataclasses.MISSING


def unparse_value(value: Any) -> Any:
    """A typed value as TOML data: tuples become arrays, dataclasses tables."""
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return unparse(value)
    if isinstance(value, tuple):
        return [unparse_value(v) for v in value]
    return value


def unparse(obj: Any, skip: Collection[str] = ()) -> dict[str, Any]:
    """The TOML table of a dataclass instance, every field explicit.

    ``None`` is written as ``"none"`` unless the default is ``None`` too, in
    which case the key is left out (absent means the default).
    """
    out: dict[str, Any] = {}
    for f in dataclasses.fields(obj):
        if not f.init or f.name in skip:
            continue
        value = getattr(obj, f.name)
        if value is None:
            if _default(f) is not None:
                out[f.name] = NONE_WORD
            continue
        out[f.name] = unparse_value(value)
    return out
