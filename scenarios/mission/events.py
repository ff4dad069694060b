"""The mission's event log entries."""
from __future__ import annotations

import math
from dataclasses import dataclass

SELECT, LAUNCH, MISS, NEUTRALISED, REACHED_FACILITY, COMPLETE = (
    "select", "launch", "miss", "neutralised", "reached_facility", "complete")
KINDS = (SELECT, LAUNCH, MISS, NEUTRALISED, REACHED_FACILITY, COMPLETE)


@dataclass(frozen=True)
class MissionEvent:
    """One thing that happened in the mission at time ``t`` (s).

    Attributes
    ----------
    t : float
        Mission time of the update that saw it, s.
    kind : str
        One of :data:`KINDS`.
    target : int or None
        The target concerned (``None`` for ``complete``, or a ``select`` with
        no target left).
    scores : tuple of float
        For ``select``: every target's decision score (7.5) at that instant,
        ``inf`` for targets out of the mission; empty otherwise.
    detail : str
        For ``neutralised``: the rule, ``"dwell"``, ``"capture"`` or ``"net"``.
    distance : float
        m: the UAV-target distance for ``launch`` and a ``dwell`` or ``capture``
        neutralisation, the projectile-target range for ``net`` and ``miss``,
        the target-facility distance for ``reached_facility``; NaN otherwise.
    """

    t: float
    kind: str
    target: int | None
    scores: tuple[float, ...] = ()
    detail: str = ""
    distance: float = math.nan
