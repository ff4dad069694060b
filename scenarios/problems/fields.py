"""The field tables of the ``chase solve`` inputs: one table per problem, read four ways.

A problem's input is described once, as a :class:`Spec` (a tuple of :class:`Field` rows:
key path, kind, unit, default, allowed range, meaning). From that one table come

- :func:`check`, the validation every input goes through before it is built into the
  problem's parameter dataclasses (one-line ``ValueError`` naming the key path and the
  allowed range);
- :func:`json_schema`, the JSON Schema (draft 2020-12) of ``chase solve P --schema``;
- :func:`text_table` and :func:`markdown_table`, the field tables of ``chase solve --help``
  and of ``docs/solve.md``.

What a table row cannot say is a cross-field rule (``v_min <= v_max``, weights summing to 1,
an index below the team size): those stay with the parameter dataclasses, which check them
when the validated input is built, and JSON Schema cannot express them either
(``docs/solve.md``, "What the schema cannot check").
"""
from __future__ import annotations

import copy
import json
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from chase.models import _validate as val

KINDS = ("number", "integer", "box", "vector", "state", "choice", "states")
"""``number``: a finite float in a range; ``integer``; ``box``: ``[lo, hi]`` with ``lo <= 0 <= hi``;
``vector``: ``size`` finite numbers; ``state``: a position (m) or velocity (m/s) of one of ``sizes``
lengths, each entry within ``limit``; ``choice``: one of ``choices``; ``states``: an array of
``{"pos", "vel"}`` objects (3D)."""

class _Required:
    """The type of :data:`REQUIRED`."""

    def __repr__(self) -> str:
        return "REQUIRED"


REQUIRED: Any = _Required()
"""The ``default`` of a required field."""


@dataclass(frozen=True)
class Field:
    """One key of a ``chase solve`` input.

    Attributes
    ----------
    path : str
        Dotted key path, ``"params.v_min"``; its first part names the object it sits in
        (``uav``, ``target``, ``params``), a path without a dot is a top-level key.
    kind : str
        One of :data:`KINDS`.
    doc : str
        What it means, one line.
    unit : str
        SI unit (``""``: dimensionless or a word).
    default : Any
        The value an absent key takes (:data:`REQUIRED`: none, the key must be given;
        ``None``: off).
    lo, hi : float or None
        The allowed range of a ``number`` or ``integer`` (``None``: unbounded that side).
    open_lo, open_hi : bool
        The range excludes ``lo`` (``hi``).
    sizes : tuple of int
        Allowed lengths of a ``vector`` or ``state``.
    limit : float
        A ``state``'s largest entry magnitude.
    choices : tuple of str
        A ``choice``'s words.
    nullable : bool
        JSON ``null`` is allowed: it means what leaving the key out means, or switches an
        optional limit off (the problem's :attr:`Spec.null`).
    """

    path: str
    kind: str
    doc: str
    unit: str = ""
    default: Any = REQUIRED
    lo: float | None = None
    hi: float | None = None
    open_lo: bool = False
    open_hi: bool = False
    sizes: tuple[int, ...] = ()
    limit: float = 0.0
    choices: tuple[str, ...] = ()
    nullable: bool = True

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ValueError(f"kind: must be one of {', '.join(KINDS)}, got {self.kind!r}")

    @property
    def required(self) -> bool:
        """The key must be given (and not ``null``)."""
        return self.default is REQUIRED

    @property
    def default_in_words(self) -> bool:
        """The default depends on other keys and is given in words (``"min(10, v_max)"``)."""
        return isinstance(self.default, str) and self.kind != "choice"

    @property
    def key(self) -> str:
        """The last part of the path."""
        return self.path.rpartition(".")[2]

    @property
    def parent(self) -> str:
        """The object holding the key (``""``: the input itself)."""
        return self.path.rpartition(".")[0]


@dataclass(frozen=True)
class Spec:
    """The input of one ``chase solve`` problem.

    Attributes
    ----------
    name : str
        The ``PROBLEM`` word.
    summary : str
        One line: the problem and its thesis equations.
    fields : tuple of Field
        Every key, in the order of the help and the docs.
    example : dict
        A realistic input (``chase solve P --example``), solved by the tests.
    null : str
        What ``null`` means for this problem's optional keys.
    exactly_one : tuple of str
        Paths of which exactly one must be given (not ``null``).
    """

    name: str
    summary: str
    fields: tuple[Field, ...]
    example: Mapping[str, Any]
    null: str = "the same as leaving the key out"
    exactly_one: tuple[str, ...] = ()

    @property
    def dims(self) -> tuple[int, ...]:
        """The state lengths the problem takes (every state vector has the same one)."""
        return next(f.sizes for f in self.fields if f.kind == "state")

    def objects(self) -> list[str]:
        """The object keys (``uav``, ``target``, ``params``), in table order."""
        return list(dict.fromkeys(f.parent for f in self.fields if f.parent))

    def children(self, parent: str) -> list[Field]:
        """The rows directly inside ``parent`` (``""``: the top level, objects excluded)."""
        return [f for f in self.fields if f.parent == parent]

    def top_keys(self) -> list[str]:
        """Every top-level key: the objects, then the plain keys."""
        objects = [p.partition(".")[0] for p in self.objects()]
        return list(dict.fromkeys([*objects, *(f.key for f in self.children(""))]))

    def object_required(self, name: str) -> bool:
        """An object is required when one of its keys is."""
        return any(f.required for f in self.fields if f.parent == name)

    def copy_example(self) -> dict[str, Any]:
        """A deep copy of :attr:`example`, safe to change."""
        return copy.deepcopy(dict(self.example))

    def example_text(self) -> str:
        """:attr:`example` as JSON text, one top-level key a line (``chase solve P --example``, the docs)."""
        lines = [f"  {json.dumps(k)}: {json.dumps(v)}" for k, v in self.example.items()]
        return "{\n" + ",\n".join(lines) + "\n}"


def state_fields(sizes: tuple[int, ...]) -> tuple[Field, ...]:
    """``uav.pos, uav.vel, target.pos, target.vel``: East-North(-Up) states of ``sizes`` entries."""
    rows = []
    for who in ("uav", "target"):
        rows += [Field(f"{who}.pos", "state", f"the {who.upper() if who == 'uav' else who}'s position", "m",
                       sizes=sizes, limit=val.MAX_POSITION, nullable=False),
                 Field(f"{who}.vel", "state", f"the {who.upper() if who == 'uav' else who}'s velocity", "m/s",
                       sizes=sizes, limit=val.MAX_SPEED, nullable=False)]
    return tuple(rows)


def dataclass_default(cls: type, name: str) -> Any:
    """The default of field ``name`` of dataclass ``cls``, tuples as lists (as JSON has them)."""
    value = getattr(cls(), name)  # every field of these parameter classes has a default
    return list(value) if isinstance(value, tuple) else value


# --- the checks --------------------------------------------------------------------------------------------------


def number(path: str, value: Any) -> float:
    """A finite JSON number (an integer too large for a float is refused, not overflowed)."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ValueError(f"{path}: must be a finite number, got {json.dumps(value)}")
    try:
        x = float(value)
    except OverflowError:
        raise ValueError(f"{path}: must be a finite number, got an integer of {len(str(abs(value)))} digits") from None
    if not math.isfinite(x):
        raise ValueError(f"{path}: must be a finite number, got {value!r}")
    return x


def vector(path: str, value: Any, sizes: tuple[int, ...]) -> np.ndarray:
    """A JSON array of one of ``sizes`` finite numbers."""
    if not isinstance(value, list) or len(value) not in sizes:
        allowed = " or ".join(map(str, sizes))
        raise ValueError(f"{path}: must be an array of {allowed} numbers, got {json.dumps(value)}")
    return np.array([number(f"{path}[{i}]", v) for i, v in enumerate(value)])


def word(path: str, value: Any, choices: tuple[str, ...]) -> str:
    """One of ``choices``."""
    if not isinstance(value, str) or value not in choices:
        raise ValueError(f"{path}: must be one of {', '.join(map(repr, choices))}, got {json.dumps(value)}")
    return value


def _g(x: float) -> str:
    # pi/2 is the bound of every angle limit; its decimal form would read as a made-up number
    return "pi/2" if x == math.pi / 2 else f"{x:g}"


def range_text(f: Field) -> str:
    """The allowed range in words: ``"in (0, 100]"``, ``"> 0"``, ``""`` (any)."""
    if f.lo is None and f.hi is None:
        return ""
    if f.hi is None:
        return f"{'>' if f.open_lo else '>='} {_g(f.lo)}"  # type: ignore[arg-type]
    if f.lo is None:
        return f"{'<' if f.open_hi else '<='} {_g(f.hi)}"
    return f"in {'(' if f.open_lo else '['}{_g(f.lo)}, {_g(f.hi)}{')' if f.open_hi else ']'}"


def _in_range(f: Field, x: float) -> bool:
    low = f.lo is None or (x > f.lo if f.open_lo else x >= f.lo)
    return low and (f.hi is None or (x < f.hi if f.open_hi else x <= f.hi))


def _check_value(f: Field, path: str, value: Any) -> None:
    if f.kind == "number":
        x = number(path, value)
        if not _in_range(f, x):
            raise ValueError(f"{path}: must be {range_text(f)}, got {x!r}")
    elif f.kind == "integer":
        val.count(path, value, int(f.lo if f.lo is not None else -val.MAX_COUNT),
                  int(f.hi if f.hi is not None else val.MAX_COUNT))
    elif f.kind == "box":
        val.interval(path, tuple(vector(path, value, (2,))), contains_zero=True)
    elif f.kind == "vector":
        vector(path, value, f.sizes)
    elif f.kind == "state":
        val.state(path, vector(path, value, f.sizes), f.sizes, f.limit)
    elif f.kind == "choice":
        word(path, value, f.choices)
    else:  # states: the teammates
        if not isinstance(value, list):
            raise ValueError(f"{path}: must be an array of {{\"pos\", \"vel\"}} objects, got {json.dumps(value)[:60]}")
        for i, item in enumerate(value):
            _keys(f"{path}[{i}]", item, ["pos", "vel"], ["pos", "vel"])
            for key, limit in (("pos", val.MAX_POSITION), ("vel", val.MAX_SPEED)):
                val.state(f"{path}[{i}].{key}", vector(f"{path}[{i}].{key}", item[key], (3,)), 3, limit)


def _keys(path: str, value: Any, allowed: list[str], required: list[str]) -> dict[str, Any]:
    if not isinstance(value, dict):
        raise ValueError(f"{path}: must be an object, got {json.dumps(value)[:60]}")
    unknown = sorted(set(value) - set(allowed))
    if unknown:
        raise ValueError(f"{path}.{unknown[0]}: unknown key (allowed: {', '.join(allowed)})")
    missing = [k for k in required if value.get(k) is None]
    if missing:
        raise ValueError(f"{path}.{missing[0]}: required key missing")
    return value


def check(spec: Spec, doc: Any) -> dict[str, Any]:
    """Validate ``doc`` against the table of ``spec``; returns ``doc`` (a one-line ``ValueError`` if not).

    Checked: objects, unknown and missing keys, types, array lengths, ranges, the same
    length for every state vector and :attr:`Spec.exactly_one`. Not checked: the
    cross-field rules of the parameter dataclasses, which the problem's builder applies.
    """
    required = [k for k in spec.top_keys() if spec.object_required(k) or
                any(f.required for f in spec.children("") if f.key == k)]
    _keys("input", doc, spec.top_keys(), required)
    for name in spec.objects():
        if name in doc or spec.object_required(name):  # an optional object given as null is no object either
            rows = spec.children(name)
            _keys(name, doc[name], [f.key for f in rows], [f.key for f in rows if f.required])
    for f in spec.fields:
        table = doc if not f.parent else doc.get(f.parent) or {}
        value = table.get(f.key)
        if value is None:
            if f.key in table and not f.nullable:
                raise ValueError(f"{f.path}: must not be null")
            continue
        _check_value(f, f.path, value)
    states = [f.path for f in spec.fields if f.kind == "state"]
    lengths = [len(doc[p.partition(".")[0]][p.partition(".")[2]]) for p in states]
    if len(set(lengths)) > 1:
        raise ValueError(f"uav, target: pos and vel must all have the same length, got {lengths}")
    if spec.exactly_one:
        given = [p for p in spec.exactly_one if (doc.get(p.partition(".")[0]) or {}).get(p.partition(".")[2])
                 is not None]
        if len(given) != 1:
            names = " or ".join(p.rpartition(".")[2] for p in spec.exactly_one)
            raise ValueError(f"{spec.exactly_one[0]}: give exactly one of {names}, got {len(given)}")
    return doc


# --- the JSON Schema ---------------------------------------------------------------------------------------------


def _value_schema(f: Field) -> dict[str, Any]:
    number_s: dict[str, Any] = {"type": "number"}
    if f.kind in ("number", "integer"):
        s: dict[str, Any] = {"type": f.kind}
        if f.lo is not None:
            s["exclusiveMinimum" if f.open_lo else "minimum"] = f.lo
        if f.hi is not None:
            s["exclusiveMaximum" if f.open_hi else "maximum"] = f.hi
        if f.kind == "integer":  # check's integer bounds when the table gives none
            s.setdefault("minimum", -val.MAX_COUNT)
            s.setdefault("maximum", val.MAX_COUNT)
    elif f.kind == "box":
        # draft 2020-12: "items" covers only the entries after "prefixItems", so each entry carries its type
        s = {"type": "array", "minItems": 2, "maxItems": 2, "items": False,
             "prefixItems": [{"type": "number", "maximum": 0}, {"type": "number", "minimum": 0}]}
    elif f.kind == "vector":
        s = {"type": "array", "items": number_s, "minItems": min(f.sizes), "maxItems": max(f.sizes)}
    elif f.kind == "state":
        s = {"type": "array", "items": {"type": "number", "minimum": -f.limit, "maximum": f.limit},
             "minItems": min(f.sizes), "maxItems": max(f.sizes)}
    elif f.kind == "choice":
        s = {"type": "string", "enum": list(f.choices)}
    else:
        item = {"type": "object", "additionalProperties": False, "required": ["pos", "vel"], "properties": {
            key: {"type": "array", "minItems": 3, "maxItems": 3,
                  "items": {"type": "number", "minimum": -limit, "maximum": limit}}
            for key, limit in (("pos", val.MAX_POSITION), ("vel", val.MAX_SPEED))}}
        s = {"type": "array", "items": item}
    if f.nullable and not f.required:
        s = {"anyOf": [s, {"type": "null"}]}
    unit = f" ({f.unit})" if f.unit else ""
    s["description"] = f"{f.doc}{unit}"
    if not f.required and f.default is not None and not f.default_in_words:
        s["default"] = f.default
    return s


def _object_schema(rows: list[Field], extra: Mapping[str, Any]) -> dict[str, Any]:
    return {"type": "object", "additionalProperties": False,
            "properties": {**{f.key: _value_schema(f) for f in rows}, **extra},
            "required": [f.key for f in rows if f.required] + [k for k in extra if k in ("uav", "target")]}


def json_schema(spec: Spec) -> dict[str, Any]:
    """The JSON Schema (draft 2020-12) of the input of ``spec``, from its table."""
    objects = {}
    for name in spec.objects():
        obj = _object_schema(spec.children(name), {})
        if name == "params" and spec.exactly_one:
            keys = [p.rpartition(".")[2] for p in spec.exactly_one]
            obj["oneOf"] = [{"required": [k], "properties": {k: {"type": "number"}}} for k in keys]
        objects[name] = obj
    top = {"$schema": "https://json-schema.org/draft/2020-12/schema",
           "title": f"chase solve {spec.name}", "description": spec.summary,
           **_object_schema(spec.children(""), objects)}
    top["required"] = [k for k in spec.top_keys() if spec.object_required(k) or
                       any(f.required for f in spec.children("") if f.key == k)]
    if len(spec.dims) > 1:  # every state vector has the same length: one branch per length
        states = [f for f in spec.fields if f.kind == "state"]
        top["anyOf"] = [{"properties": {who: {"properties": {f.key: {"minItems": n, "maxItems": n}
                                                             for f in states if f.parent == who}}
                                        for who in ("uav", "target")}} for n in spec.dims]
    return top


# --- the tables of the help and the docs -------------------------------------------------------------------------


def _type_text(f: Field) -> str:
    if f.kind == "state":
        return f"[{' or '.join(map(str, f.sizes))} numbers]"
    if f.kind == "vector":
        return f"[{f.sizes[0]} numbers]"
    return {"box": "[lo, hi]", "choice": "string", "states": "[{pos, vel}, ...]"}.get(f.kind, f.kind)


def _allowed_text(f: Field) -> str:
    if f.kind == "choice":
        return " | ".join(f.choices)
    if f.kind == "box":
        return "lo <= 0 <= hi"
    if f.kind in ("state", "states"):
        limit = f.limit or val.MAX_POSITION
        return f"entries in [-{limit:g}, {limit:g}]" if f.kind == "state" else "3D states"
    return range_text(f)


def _default_text(f: Field) -> str:
    if f.required:
        return "required"
    if f.default is None:
        return "off" if f.nullable else "-"
    if f.default_in_words:
        return f.default
    if isinstance(f.default, float):
        return f"{f.default:g}"
    if isinstance(f.default, list):
        return "[" + ", ".join(f"{x:g}" for x in f.default) + "]"
    return json.dumps(f.default)


def rows(spec: Spec) -> list[tuple[str, str, str, str, str, str]]:
    """``(key, type, unit, default, allowed, meaning)`` per field."""
    return [(f.path, _type_text(f), f.unit or "-", _default_text(f), _allowed_text(f) or "any", f.doc)
            for f in spec.fields]


HEADER = ("key", "type", "unit", "default", "allowed", "meaning")


def text_table(spec: Spec) -> str:
    """The fields of ``spec`` as a plain-text table (``chase solve --help``)."""
    table = [HEADER, *rows(spec)]
    widths = [max(len(r[i]) for r in table) for i in range(len(HEADER) - 1)]
    lines = ["  " + "  ".join(c.ljust(w) for c, w in zip(r, widths)) + "  " + r[-1] for r in table]
    return "\n".join([f"{spec.name}: {spec.summary}", *lines, f"  null: {spec.null}"])


def markdown_table(spec: Spec) -> str:
    """The fields of ``spec`` as a Markdown table (``docs/solve.md``)."""
    def cell(text: str) -> str:
        return text.replace("|", "\\|")

    lines = ["| " + " | ".join(HEADER) + " |", "|" + "---|" * len(HEADER)]
    lines += ["| " + " | ".join(f"`{cell(c)}`" if i == 0 else cell(c) for i, c in enumerate(r)) + " |"
              for r in rows(spec)]
    return "\n".join(lines)
