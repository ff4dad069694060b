"""A campaign's stored runs as numpy columns, grouped by variant, read from ``runs.sqlite`` in one pass.

The summary (:mod:`chase.scenarios.campaigns.summary`) and the chapter reports
(:mod:`chase.scenarios.campaigns.reports`) read every run of every variant once per metric. Held
as :class:`~chase.scenarios.campaigns.store.RunRecord` objects, 60,000 runs of about 70 metrics
are some four million Python objects and every such read a scan of all of them; here each
variant's runs are arrays in run-index order, one float and one kind code per cell, so a read is a
mask over one variant's column. :meth:`RunColumns.from_store` streams the rows from SQLite in
chunks of :data:`CHUNK`, so no more than one chunk of decoded metrics is alive at a time.

A cell keeps what ``runs.csv`` needs to write it exactly as stored: its kind (absent, integer,
float, string, other) and, when a float cannot hold it (a string, a flag, an integer beyond
2**53, a float subclass), the value itself in :attr:`MetricColumn.exact`.
"""
from __future__ import annotations

import json
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from chase.scenarios.campaigns.store import RunRecord, RunStore, dumps

CHUNK = 1024
"""Rows decoded at a time: large enough that numpy's per-call overhead is small, small enough to hold."""
ABSENT, INT, FLOAT, STR, OTHER = range(5)
"""Kinds of cell: missing or ``None``; a number (``int`` or ``float``, not ``bool``); a string; anything else."""
_EXACT_INT = 2**53  # integers up to this magnitude survive the round trip through float64
_PLAIN = (int, float)


def _kind_of_type(kind: type) -> int:
    """A value's kind from its type: a subclass counts as its base, ``bool`` (an ``int``) as :data:`OTHER`."""
    if kind is type(None):
        return ABSENT
    if issubclass(kind, bool):
        return OTHER
    if issubclass(kind, int):
        return INT
    if issubclass(kind, float):
        return FLOAT
    return STR if issubclass(kind, str) else OTHER


@dataclass
class MetricColumn:
    """One metric of one variant's runs, in run-index order.

    Attributes
    ----------
    values : numpy.ndarray
        float64; the number of an :data:`INT` or :data:`FLOAT` cell, NaN elsewhere.
    kinds : numpy.ndarray
        uint8, one of :data:`ABSENT`, :data:`INT`, :data:`FLOAT`, :data:`STR`, :data:`OTHER` per cell.
    exact : dict
        Position -> the stored value, for the cells ``values`` does not hold exactly (strings,
        flags, integers beyond 2**53, subclasses of ``int`` and ``float``).
    """

    values: np.ndarray
    kinds: np.ndarray
    exact: dict[int, Any] = field(default_factory=dict)

    @classmethod
    def empty(cls, n: int) -> MetricColumn:
        return cls(np.full(n, np.nan), np.zeros(n, dtype=np.uint8))

    def fill(self, start: int, cells: Sequence[Any]) -> None:
        """Set positions ``start .. start + len(cells) - 1`` from the decoded values ``cells`` (``None``: absent)."""
        stop = start + len(cells)
        types = set(map(type, cells))
        lookup = {t: _kind_of_type(t) for t in types}
        if types <= {float}:  # the common case: a float metric of runs that all have it
            self.values[start:stop] = cells
            self.kinds[start:stop] = FLOAT
            return
        kinds = np.fromiter(map(lookup.__getitem__, map(type, cells)), dtype=np.uint8, count=len(cells))
        numeric = (kinds == INT) | (kinds == FLOAT)
        if types <= {int, float}:
            values = np.array(cells, dtype=float)
        else:
            values = np.array([float(v) if k in (INT, FLOAT) else np.nan for v, k in zip(cells, kinds.tolist())])
        self.values[start:stop] = values
        self.kinds[start:stop] = kinds
        inexact = (kinds == STR) | (kinds == OTHER) | ((kinds == INT) & (np.abs(values) > _EXACT_INT))
        if not types <= {int, float, type(None)}:
            inexact |= numeric & np.array([type(v) not in _PLAIN for v in cells])
        for i in np.flatnonzero(inexact).tolist():
            self.exact[start + i] = cells[i]

    def cells(self, start: int, stop: int) -> list[Any]:
        """The stored values of positions ``start .. stop - 1`` as ``runs.csv`` writes them (``""``: absent)."""
        kinds = self.kinds[start:stop]
        has_exact = bool(self.exact) and any(start <= i < stop for i in self.exact)
        if not has_exact and np.all(kinds == FLOAT):
            return self.values[start:stop].tolist()
        if not has_exact and np.all(kinds == INT):
            return self.values[start:stop].astype(np.int64).tolist()
        out: list[Any] = []
        for position, (kind, value) in enumerate(zip(kinds.tolist(), self.values[start:stop].tolist()), start):
            if position in self.exact:
                out.append(self.exact[position])
            else:
                out.append("" if kind == ABSENT else int(value) if kind == INT else value)
        return out


@dataclass
class VariantRuns:
    """The stored runs of one variant, in run-index order.

    Attributes
    ----------
    index, seed : numpy.ndarray
        int64 run indices (increasing) and seeds.
    ok : numpy.ndarray
        bool, the run finished ``"ok"`` (else ``"failed"``).
    wall_time : numpy.ndarray
        float64, s.
    errors : dict
        Position -> the error text of a failed run.
    overrides : list of str
        Each run's overrides as ``runs.csv`` writes them (a JSON object).
    metrics : dict
        Metric name -> :class:`MetricColumn`; a metric no run of the variant has is absent.
    """

    index: np.ndarray
    seed: np.ndarray
    ok: np.ndarray
    wall_time: np.ndarray
    errors: dict[int, str]
    overrides: list[str]
    metrics: dict[str, MetricColumn]

    @property
    def size(self) -> int:
        return int(self.index.size)


def _variant(n: int, chunks: Iterable[list[tuple[int, int, str, str | None, str, dict[str, Any], float]]],
             names: dict[str, None]) -> VariantRuns:
    """Fill one variant's columns from chunks of ``(index, seed, status, error, overrides, metrics, wall_time)``,
    ``n`` rows in all, ``overrides`` in ``runs.csv``'s form; adds metric names to ``names`` as first seen."""
    runs = VariantRuns(np.zeros(n, dtype=np.int64), np.zeros(n, dtype=np.int64), np.zeros(n, dtype=bool),
                       np.zeros(n), {}, [], {})
    start = 0
    for chunk in chunks:
        stop = start + len(chunk)
        index, seed, status, error, overrides, metrics, wall = zip(*chunk)
        runs.index[start:stop], runs.seed[start:stop], runs.wall_time[start:stop] = index, seed, wall
        unknown = set(status) - {"ok", "failed"}
        if unknown:
            raise ValueError(f"run status must be 'ok' or 'failed', got {sorted(unknown)!r}")
        runs.ok[start:stop] = [s == "ok" for s in status]
        runs.errors.update((start + i, e) for i, e in enumerate(error) if e)
        runs.overrides.extend(overrides)
        for m in metrics:
            if not m.keys() <= names.keys():
                names.update(dict.fromkeys(m))
        for name in names:
            cells = [m.get(name) for m in metrics]
            if name not in runs.metrics:
                if all(c is None for c in cells):
                    continue  # no run of the variant has it so far: no column
                runs.metrics[name] = MetricColumn.empty(n)
            runs.metrics[name].fill(start, cells)
        start = stop
    if start != n:
        raise RuntimeError(f"expected {n} runs, read {start}")  # the store changed under the read
    if np.any(np.diff(runs.index) <= 0):
        raise ValueError("a variant's runs must have distinct run indices")
    return runs


@dataclass
class RunColumns:
    """A campaign's stored runs: per variant (in the campaign's order) its :class:`VariantRuns`.

    Attributes
    ----------
    variants : dict
        Variant name -> its runs; every requested variant, with no runs if none is stored.
    names : list of str
        Every metric name, in first-seen order over the runs sorted by (variant, run index).
    """

    variants: dict[str, VariantRuns]
    names: list[str]

    @classmethod
    def from_store(cls, store: RunStore, variants: Sequence[str], runs: int) -> RunColumns:
        """The runs ``0 .. runs - 1`` of ``variants`` in ``store``, each row read and decoded once."""
        names: dict[str, None] = {}

        def decoded(variant: str) -> Iterator[list[tuple[int, int, str, str | None, str, dict[str, Any], float]]]:
            for rows in store.chunks(variant, runs, CHUNK):
                yield [(index, seed, status, error, dumps(dict(json.loads(overrides))), json.loads(metrics), wall)
                       for index, seed, status, error, overrides, metrics, wall in rows]

        out = {v: _variant(store.count(v, runs), decoded(v), names) for v in variants}
        return cls(out, list(names))

    @classmethod
    def from_records(cls, records: Iterable[RunRecord], variants: Sequence[str] | None = None,
                     runs: int | None = None) -> RunColumns:
        """The same from records in memory: ``variants`` (default: in first-seen order) and indices below ``runs``."""
        records = list(records)
        order = list(dict.fromkeys(r.variant for r in records)) if variants is None else list(variants)
        names: dict[str, None] = {}
        out = {}
        for variant in order:
            mine = sorted((r for r in records if r.variant == variant and (runs is None or r.index < runs)),
                          key=lambda r: r.index)
            rows = [(r.index, r.seed, r.status, r.error, dumps(dict(r.overrides)), r.metrics, r.wall_time)
                    for r in mine]
            out[variant] = _variant(len(rows), [rows[i:i + CHUNK] for i in range(0, len(rows), CHUNK)], names)
        return cls(out, list(names))

    def numbers(self, variant: str, metric: str) -> tuple[np.ndarray, np.ndarray]:
        """``(run indices, values)`` of the finite numbers of ``metric`` in ``variant``'s ok runs, by run index."""
        runs = self.variants.get(variant)
        column = None if runs is None else runs.metrics.get(metric)
        if runs is None or column is None:
            return np.zeros(0, dtype=np.int64), np.zeros(0)
        keep = runs.ok & ((column.kinds == INT) | (column.kinds == FLOAT)) & np.isfinite(column.values)
        return runs.index[keep], column.values[keep]

    def values(self, variant: str, metric: str) -> np.ndarray:
        """The finite numbers of ``metric`` in ``variant``'s ok runs, by run index."""
        return self.numbers(variant, metric)[1]
