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
import tomllib
from typing import Any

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


def _assign(node: Any, parts: list[str | int], value: Any, where: str) -> None:
    head, rest = parts[0], parts[1:]
    if isinstance(node, list):
        if isinstance(head, str):
            for i, item in enumerate(node):
                _assign(item, parts, value, f"{where}[{i}]")
            return
        if not 0 <= head < len(node):
            raise ValueError(f"{where}[{head}]: index out of range ({len(node)} entries)")
        if rest:
            _assign(node[head], rest, value, f"{where}[{head}]")
        else:
            node[head] = value
        return
    if not isinstance(node, dict):
        raise ValueError(f"{where}: is a value, not a table")
    if isinstance(head, int):
        raise ValueError(f"{where}: is a table, not an array")
    here = f"{where}.{head}" if where else head
    if not rest:
        node[head] = value
        return
    if head not in node:
        node[head] = {}
    _assign(node[head], rest, value, here)


def apply_overrides(table: dict[str, Any], overrides: list[str]) -> None:
    """Apply each ``key=value`` of ``overrides`` to ``table`` in place, in order."""
    for text in overrides:
        _key, parts, value = parse_override(text)
        _assign(table, parts, value, "")
