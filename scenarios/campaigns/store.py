"""The campaign's run store: one SQLite row per finished run, committed as it finishes.

``DIR/runs.sqlite`` is in WAL mode with ``synchronous = FULL`` and each run is its own
transaction, so a campaign killed at any instant (SIGKILL, power cut) keeps every run that had
finished and ``--resume`` runs only the rest. ``(variant, run_index)`` is the primary key and
rows are only ever inserted, never replaced, so a resumed campaign cannot duplicate or alter an
earlier run. Only the campaign's parent process writes; workers return records.
"""
from __future__ import annotations

import fcntl
import json
import math
import sqlite3
from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

_SCHEMA = """
CREATE TABLE IF NOT EXISTS campaign (
    key   TEXT PRIMARY KEY,
    value TEXT NOT NULL
);
CREATE TABLE IF NOT EXISTS runs (
    variant   TEXT    NOT NULL,
    run_index INTEGER NOT NULL,
    seed      INTEGER NOT NULL,
    status    TEXT    NOT NULL CHECK (status IN ('ok', 'failed')),
    error     TEXT,
    overrides TEXT    NOT NULL,
    metrics   TEXT    NOT NULL,
    wall_time REAL    NOT NULL,
    PRIMARY KEY (variant, run_index)
);
"""


def _json_safe(value: Any) -> Any:
    """Non-finite floats become ``null``: strict JSON has no NaN or infinity."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, (list, tuple)):
        return [_json_safe(v) for v in value]
    if isinstance(value, Mapping):
        return {str(k): _json_safe(v) for k, v in value.items()}
    return value


def dumps(value: Any) -> str:
    """Strict, deterministic JSON."""
    return json.dumps(_json_safe(value), allow_nan=False, sort_keys=False, separators=(",", ":"))


@dataclass(frozen=True)
class RunRecord:
    """One finished run of one variant.

    Attributes
    ----------
    variant : str
        Variant name from ``[campaign.variants]``.
    index : int
        Run index ``0 .. runs-1``; with the campaign seed it fixes ``seed`` and ``overrides``.
    seed : int
        Seed handed to the closed loop.
    status : str
        ``"ok"`` or ``"failed"``.
    error : str or None
        ``"ExceptionType: message"`` of a failed run.
    overrides : tuple
        The run's sampled initial conditions and the variant's overrides, as applied.
    metrics : dict
        Flat metric name -> number or string (``None`` for a non-finite number); empty if failed.
    wall_time : float
        Seconds spent in the run, in the worker.
    """

    variant: str
    index: int
    seed: int
    status: str
    error: str | None
    overrides: tuple[tuple[str, Any], ...]
    metrics: dict[str, int | float | str | None]
    wall_time: float


class CampaignError(ValueError):
    """A user mistake about the campaign itself (its folder, its store, a resume that does not match)."""


class RunStore:
    """``runs.sqlite`` of one campaign directory.

    Parameters
    ----------
    path : pathlib.Path
        The database file; created (with its folder) if absent.
    """

    def __init__(self, path: Path) -> None:
        path.parent.mkdir(parents=True, exist_ok=True)
        self.path = path
        if path.exists() and not path.is_file():
            raise CampaignError(f"{path}: not a file; a campaign store is the file runs.sqlite, move this away")
        # One writer per store: a second `chase mc --resume` into the folder would run the same runs twice. The
        # lock is an flock on the file itself, which SQLite's own (fcntl) locks do not see, and it dies with us.
        self._lock = path.open("ab")
        try:
            fcntl.flock(self._lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            self._lock.close()
            raise CampaignError(f"{path}: another chase process is writing this campaign; wait for it to end or "
                                "choose another --out") from None
        try:
            self._db = sqlite3.connect(path, isolation_level=None)
            self._db.execute("PRAGMA journal_mode = WAL")
            self._db.execute("PRAGMA synchronous = FULL")
            self._db.executescript(_SCHEMA)
        except sqlite3.DatabaseError as exc:
            self._lock.close()
            raise CampaignError(f"{path}: not a readable campaign store ({exc}); move it away and run the campaign "
                                "into a new --out") from None

    def close(self) -> None:
        self._db.close()
        self._lock.close()

    def __enter__(self) -> RunStore:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def identity(self) -> dict[str, Any] | None:
        """The stored description of the campaign, ``None`` for a new store."""
        row = self._db.execute("SELECT value FROM campaign WHERE key = 'identity'").fetchone()
        if row is None:
            return None
        try:
            identity = json.loads(row[0])
        except (TypeError, json.JSONDecodeError):
            identity = None
        if not isinstance(identity, dict):
            raise CampaignError(f"{self.path}: its campaign identity is damaged (not a JSON object); move the store "
                                "away and run the campaign into a new --out")
        return identity

    def set_identity(self, identity: Mapping[str, Any]) -> None:
        with self._transaction():
            self._db.execute("INSERT OR REPLACE INTO campaign (key, value) VALUES ('identity', ?)",
                             (dumps(identity),))

    def done(self) -> set[tuple[str, int]]:
        """``(variant, index)`` of every stored run, finished ok or failed."""
        return {(v, int(i)) for v, i in self._db.execute("SELECT variant, run_index FROM runs")}

    def add(self, record: RunRecord) -> None:
        """Insert one run in its own durable transaction (a duplicate raises ``sqlite3.IntegrityError``)."""
        with self._transaction():
            self._db.execute(
                "INSERT INTO runs (variant, run_index, seed, status, error, overrides, metrics, wall_time)"
                " VALUES (?, ?, ?, ?, ?, ?, ?, ?)",
                (record.variant, record.index, record.seed, record.status, record.error,
                 dumps([list(o) for o in record.overrides]), dumps(record.metrics), record.wall_time),
            )

    def records(self) -> Iterator[RunRecord]:
        """All stored runs ordered by variant name and index."""
        rows = self._db.execute(
            "SELECT variant, run_index, seed, status, error, overrides, metrics, wall_time"
            " FROM runs ORDER BY variant, run_index")
        for variant, index, seed, status, error, overrides, metrics, wall_time in rows:
            yield RunRecord(variant, int(index), int(seed), status, error,
                            tuple((k, v) for k, v in json.loads(overrides)), json.loads(metrics), float(wall_time))

    def count(self, variant: str, runs: int) -> int:
        """How many runs of ``variant`` with an index below ``runs`` are stored."""
        row = self._db.execute("SELECT COUNT(*) FROM runs WHERE variant = ? AND run_index < ?", (variant, runs))
        return int(row.fetchone()[0])

    def chunks(self, variant: str, runs: int, size: int) -> Iterator[list[tuple[Any, ...]]]:
        """The raw rows ``(run_index, seed, status, error, overrides, metrics, wall_time)`` of ``variant``'s runs
        below index ``runs``, by index, ``size`` at a time (``overrides`` and ``metrics`` as their JSON text).

        One pass over the primary key's range of the variant: a reader that decodes as it goes holds one
        chunk, not the campaign.
        """
        rows = self._db.execute(
            "SELECT run_index, seed, status, error, overrides, metrics, wall_time FROM runs"
            " WHERE variant = ? AND run_index < ? ORDER BY run_index", (variant, runs))
        while chunk := rows.fetchmany(size):
            yield chunk

    @contextmanager
    def _transaction(self) -> Iterator[None]:
        """``BEGIN IMMEDIATE`` ... ``COMMIT``, or ``ROLLBACK`` if the body raises."""
        self._db.execute("BEGIN IMMEDIATE")
        try:
            yield
        except BaseException:
            self._db.execute("ROLLBACK")
            raise
        self._db.execute("COMMIT")
