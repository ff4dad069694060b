"""Named layout of a flat parameter vector ``p``.

Stage problems take all their data (states, bounds, limits) in one flat
parameter vector so that one ``opti.parameter`` (and one CasADi Function
input) carries it. A :class:`Layout` names the slices, splits a symbolic or
numeric ``p`` into fields and packs a mapping of values back into a vector.
"""
from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike


class Layout:
    """Ordered fields ``(name, size)`` of a flat parameter vector.

    Parameters
    ----------
    fields : sequence of (str, int)
        Field names and sizes, in vector order.
    """

    def __init__(self, fields: Sequence[tuple[str, int]]) -> None:
        self.fields = tuple((str(n), int(s)) for n, s in fields)
        self.names = tuple(n for n, _ in self.fields)
        if len(set(self.names)) != len(self.names):
            raise ValueError(f"fields: names must be unique, got {list(self.names)}")
        offsets = np.cumsum([0] + [s for _, s in self.fields])
        self._slices = {n: slice(int(offsets[i]), int(offsets[i + 1])) for i, (n, _) in enumerate(self.fields)}
        self.size = int(offsets[-1])

    def split(self, p: Any) -> dict[str, Any]:
        """The fields of ``p`` (CasADi column or 1-D array); size-1 fields as scalars."""
        out = {}
        for name, size in self.fields:
            part = p[self._slices[name]]
            out[name] = part[0] if size == 1 else part
        return out

    def pack(self, values: Mapping[str, ArrayLike]) -> np.ndarray:
        """A flat float vector from one value per field (all fields required)."""
        missing = set(self.names) - set(values)
        if missing:
            raise ValueError(f"parameters: missing {sorted(missing)}")
        p = np.empty(self.size)
        for name, size in self.fields:
            arr = np.asarray(values[name], dtype=float).ravel()
            if arr.size != size:
                raise ValueError(f"{name}: expected {size} values, got {arr.size}")
            p[self._slices[name]] = arr
        return p

    def get(self, p: np.ndarray, name: str) -> np.ndarray:
        """One field of a numeric vector ``p`` (a view)."""
        return np.asarray(p)[self._slices[name]]
