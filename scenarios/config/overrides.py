"""``--set dotted.key=value``: command-line overrides of a scenario table.

The value is a TOML literal, parsed by ``tomllib`` as ``x = <value>``; a bare
word that is not TOML (``--set uav.controller.type=pn``) is taken as a string.
Nothing is evaluated. The key path uses ``.`` for tables and ``[i]`` for
entries of an array of tables; a key under an array without an index sets
every entry (``uav.r_min=90`` changes all UAVs). Missing tables are created;
whether the key exists is then checked by the scenario's validation, like any
key in a file.
"""
from __future__ import annotations

import re
from typing import Any

import tomllib

_PART = re.compile(r"([A-Za-z0-9_-]+)((?:\[\d+\])*)")
_BARE_WORD = re.compile(r"[A-Za-z_][A-Za-z0-9_-]*")


def parse_path(text: str) -> list[str | int]:
    """``"uav[1].controller.gain"`` -> ``["uav", 1, "controller", "gain"]``."""
    parts: list[str | int] = []
    for piece in text.split("."):
        m = _PART.fullmatch(piece)
        if m is None:
            raise ValueError(f"--set {text}: not a key path (expected e.g. uav.r_min or uav[0].pos)")
        parts.append(m.group(1))
        parts.extend(int(i) for i in re.findall(r"\d+", m.group(2)))
    return parts


def parse_value(key: str, text: str) -> Any:
    """The TOML literal ``text`` (or ``text`` itself when it is a bare word)."""
    if "\n" in text or "\r" in text:
        raise ValueError(f"--set {key}: the value must be on one line")
    try:
        return tomllib.loads(f"x = {text}")["x"]
    except RecursionError:
        raise ValueError(f"--set {key}: arrays or tables nested too deeply") from None
    except tomllib.TOMLDecodeError:
        if _BARE_WORD.fullmatch(text):
            return text
        raise ValueError(f"--set {key}: {text!r} is not a TOML value (quote strings, e.g. key='\"a b\"')") from None


def parse_override(text: str) -> tuple[str, list[str | int], Any]:
    """Split ``"key=value"`` into the key text, its path and the parsed value."""
    key, sep, value = text.partition("=")
    key = key.strip()
    if not sep or not key:
        raise ValueError(f"--set {text}: expected dotted.key=value")
    return key, parse_path(key), parse_value(key, value.strip())


def _assign(table: dict[str, Any], parts: list[str | int], value: Any, where: str) -> None:
    """Set ``parts`` (a key, its indices, then the rest) below ``table``, whose path is ``where``."""
    key, rest = str(parts[0]), list(parts[1:])  # a path starts with a key, and so does what follows its indices
    here = f"{where}.{key}" if where else key
    indices: list[int] = []
    while rest and isinstance(rest[0], int):
        indices.append(rest[0])
        del rest[0]
    if not rest and not indices:
        table[key] = value
        return
    if key not in table:
        if indices:
            raise ValueError(f"{here}: not in the scenario, cannot index it")
        table[key] = {}
    # The slot to set is a key of a table or, below an index, a position in an array: parent is either.
    parent: Any = table
    slot: str | int = key
    node = table[key]
    for i in indices:
        if isinstance(node, dict):
            if i == 0:
                continue  # a single table is an array of one
            raise ValueError(f"{here}[{i}]: index out of range ({here} is a single table)")
        if not isinstance(node, list):
            raise ValueError(f"{here}: is not an array")
        if not 0 <= i < len(node):
            raise ValueError(f"{here}[{i}]: index out of range ({len(node)} entries)")
        parent, slot, node = node, i, node[i]
        here = f"{here}[{i}]"
    if not rest:
        parent[slot] = value
        return
    if isinstance(node, dict):
        _assign(node, rest, value, here)
    elif isinstance(node, list) and node and all(isinstance(item, dict) for item in node):
        for i, item in enumerate(node):
            _assign(item, rest, value, f"{here}[{i}]")
    else:
        raise ValueError(f"{here}: is a value, not a table")


def apply_overrides(table: dict[str, Any], overrides: list[str]) -> None:
    """Apply each ``key=value`` of ``overrides`` to ``table`` in place, in order."""
    for text in overrides:
        _, parts, value = parse_override(text)
        _assign(table, parts, value, "")
