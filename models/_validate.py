"""One-line validation helpers for the frozen parameter dataclasses.

Every helper raises ``ValueError`` with a single line that names the field and
the allowed range, so the CLI can print it unchanged and exit with status 2.
"""
from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike


def finite(name: str, value: float) -> float:
    """Require a finite real number."""
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name}: must be a real number, got {value!r}") from None
    if not math.isfinite(x):
        raise ValueError(f"{name}: must be finite, got {value!r}")
    return x


def positive(name: str, value: float) -> float:
    """Require ``value > 0``."""
    x = finite(name, value)
    if x <= 0:
        raise ValueError(f"{name}: must be > 0, got {value!r}")
    return x


def nonnegative(name: str, value: float) -> float:
    """Require ``value >= 0``."""
    x = finite(name, value)
    if x < 0:
        raise ValueError(f"{name}: must be >= 0, got {value!r}")
    return x


def in_range(name: str, value: float, lo: float, hi: float, *, open_lo: bool = False) -> float:
    """Require ``lo <= value <= hi`` (``lo < value`` when ``open_lo``)."""
    x = finite(name, value)
    if (x <= lo if open_lo else x < lo) or x > hi:
        left = "(" if open_lo else "["
        raise ValueError(f"{name}: must be in {left}{lo:g}, {hi:g}], got {value!r}")
    return x


def interval(name: str, value: Sequence[float], *, contains_zero: bool = False) -> tuple[float, float]:
    """Require a pair ``(lo, hi)`` with ``lo <= hi`` (and ``lo <= 0 <= hi`` if asked).

    Acceleration boxes must contain zero so that coasting is always feasible.
    """
    if isinstance(value, (str, bytes)) or not isinstance(value, Sequence | np.ndarray) or len(value) != 2:
        raise ValueError(f"{name}: must be a pair [lo, hi], got {value!r}")
    lo, hi = (finite(f"{name}[{i}]", v) for i, v in enumerate(value))
    if lo > hi:
        raise ValueError(f"{name}: must satisfy lo <= hi, got [{lo:g}, {hi:g}]")
    if contains_zero and not lo <= 0.0 <= hi:
        raise ValueError(f"{name}: must contain 0 (lo <= 0 <= hi), got [{lo:g}, {hi:g}]")
    return lo, hi


def vector(name: str, value: ArrayLike, size: int | tuple[int, ...]) -> np.ndarray:
    """Require a finite vector of one of the given lengths; returns a float copy."""
    sizes = (size,) if isinstance(size, int) else size
    arr = np.asarray(value, dtype=float)
    if arr.ndim != 1 or arr.size not in sizes:
        allowed = " or ".join(str(s) for s in sizes)
        raise ValueError(f"{name}: must be a vector of length {allowed}, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name}: must be finite, got {arr.tolist()}")
    return arr.copy()


MAX_COUNT = 1_000_000
"""The largest sample count, grid size or iteration limit a table may set: past it a run allocates gigabytes or
runs for hours before a check could say so."""
MAX_STAGES = 1000
"""The longest horizon (stages) of an NLP built by Opti: its build time and memory grow with the stages (the
thesis' horizons have 10-20)."""


def count(name: str, value: object, lo: int, hi: int = MAX_COUNT) -> int:
    """Require an integer in ``[lo, hi]`` (one-line ValueError naming the field)."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < lo:
        raise ValueError(f"{name}: must be an integer >= {lo}, got {value!r}")
    if value > hi:
        raise ValueError(f"{name}: must be an integer <= {hi}, got {value!r}")
    return int(value)


MAX_STEP = 100.0
"""s: the longest prediction step of a problem (the thesis' are 0.1-2 s); past it a one-step prediction says
nothing and the samplers' bisections run for minutes."""
MAX_POSITION = 1e7
"""m: the largest position coordinate of a problem's state (ten times the Earth's radius over 6)."""
MAX_SPEED = 1e4
"""m/s: the largest velocity component of a problem's state."""


def step(name: str, value: float) -> float:
    """Require a prediction step in ``(0, MAX_STEP]`` s."""
    return in_range(name, value, 0.0, MAX_STEP, open_lo=True)


def state(name: str, value: ArrayLike, size: int | tuple[int, ...], limit: float) -> np.ndarray:
    """A finite vector whose every entry lies in ``[-limit, limit]``."""
    arr = vector(name, value, size)
    if np.any(np.abs(arr) > limit):
        raise ValueError(f"{name}: every entry must lie in [-{limit:g}, {limit:g}], got {arr.tolist()}")
    return arr


def stages(name: str, value: object) -> int:
    """Require a horizon length in ``[1, MAX_STAGES]``."""
    return count(name, value, 1, MAX_STAGES)
