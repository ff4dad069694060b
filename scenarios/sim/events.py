"""Discrete events of a closed loop and the conditions that end it.

- ``capture``: a UAV within ``capture_radius`` of an active target (thesis
  7.6.1: 2 m); the target is neutralised.
- ``neutralised``: a target leaves the mission, by capture or by engagement,
  i.e. a UAV within ``engage_radius`` for ``engage_time`` seconds (7.7).
  A neutralised target is frozen and no longer steps, senses or counts.
- ``collision``: two UAVs closer than ``collision_radius``; with ``collision_radius = None`` the UAVs fly
  independent engagements that share only a time axis (ch4-fpa-options), and no UAV-UAV event is recorded.
- ``leave_arena``: an agent outside the arena box.

Collisions and arena exits are reported when they begin, not at every step.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from chase.models import _validate as val

STOP_CONDITIONS = ("capture", "all_neutralised", "collision", "leave_arena")


@dataclass(frozen=True)
class Arena:
    """The box agents must stay in (table ``[arena]``), m East-North-Up."""

    lo: tuple[float, float, float] = (-10000.0, -10000.0, -100.0)  # m
    hi: tuple[float, float, float] = (10000.0, 10000.0, 5000.0)  # m

    def __post_init__(self) -> None:
        lo, hi = val.vector("lo", self.lo, 3), val.vector("hi", self.hi, 3)
        if np.any(hi <= lo):
            raise ValueError(f"hi: must exceed lo on every axis, got lo {lo.tolist()}, hi {hi.tolist()}")
        object.__setattr__(self, "lo", tuple(lo.tolist()))
        object.__setattr__(self, "hi", tuple(hi.tolist()))

    def contains(self, p: np.ndarray) -> bool:
        """Whether ``p`` lies in the closed box, axis by axis."""
        q = np.asarray(p, dtype=float)
        return bool(np.all(q >= np.asarray(self.lo)) and np.all(q <= np.asarray(self.hi)))


@dataclass(frozen=True)
class EventParams:
    """Event thresholds and stop conditions (table ``[events]``)."""

    capture_radius: float | None = None  # m; None: no capture
    engage_radius: float | None = None  # m; None: no neutralisation by engagement
    engage_time: float = 5.0  # s, dwell inside engage_radius that neutralises (7.7)
    collision_radius: float | None = 1.0  # m, UAV-UAV separation that counts as a collision; None: UAVs independent
    stop_on: tuple[str, ...] = ("all_neutralised", "collision")  # subset of STOP_CONDITIONS

    def __post_init__(self) -> None:
        if self.capture_radius is not None:
            val.positive("capture_radius", self.capture_radius)
        if self.engage_radius is not None:
            val.positive("engage_radius", self.engage_radius)
        val.positive("engage_time", self.engage_time)
        if self.collision_radius is not None:
            val.positive("collision_radius", self.collision_radius)
        elif "collision" in self.stop_on:
            raise ValueError("stop_on: 'collision' needs a collision_radius (it is none: the UAVs are independent)")
        for name in self.stop_on:
            if name not in STOP_CONDITIONS:
                raise ValueError(f"stop_on: unknown condition {name!r} (known: {', '.join(STOP_CONDITIONS)})")


@dataclass(frozen=True)
class Event:
    """Something that happened at sample ``step`` (time ``t``, s) to ``agents``."""

    t: float
    step: int
    kind: str
    agents: tuple[str, ...]
    detail: str = ""


class EventMonitor:
    """Detects events on each new sample and decides whether the run stops.

    Parameters
    ----------
    params : EventParams
    arena : Arena
    uav_names, target_names : sequence of str
    """

    def __init__(self, params: EventParams, arena: Arena, uav_names: list[str], target_names: list[str]) -> None:
        self.params = params
        self.arena = arena
        self.uav_names = list(uav_names)
        self.target_names = list(target_names)
        self.active = np.ones(len(target_names), dtype=bool)
        self.events: list[Event] = []
        self._dwell = np.zeros((len(uav_names), len(target_names)))
        self._colliding: set[tuple[int, int]] = set()
        self._outside: set[str] = set()

    def _neutralise(self, t: float, step: int, j: int, how: str) -> None:
        self.active[j] = False
        self.events.append(Event(t, step, "neutralised", (self.target_names[j],), how))

    def _collisions(self, t: float, step: int, uav_pos: np.ndarray, radius: float) -> set[str]:
        """Record the UAV pairs that come within ``radius`` (m) at this sample; ``{"collision"}`` if one did."""
        new: set[str] = set()
        for i in range(len(uav_pos)):
            for k in range(i + 1, len(uav_pos)):
                if float(np.linalg.norm(uav_pos[i] - uav_pos[k])) >= radius:
                    self._colliding.discard((i, k))
                elif (i, k) not in self._colliding:
                    self._colliding.add((i, k))
                    self.events.append(Event(t, step, "collision", (self.uav_names[i], self.uav_names[k])))
                    new.add("collision")
        return new

    def check(self, step: int, t: float, dt: float, uav_pos: np.ndarray, target_pos: np.ndarray) -> str | None:
        """Record the events of sample ``step``; returns the stop condition met, if any."""
        p = self.params
        new: set[str] = set()
        was_active = bool(self.active.any())
        d = np.linalg.norm(uav_pos[:, None, :] - target_pos[None, :, :], axis=2)
        for j in np.flatnonzero(self.active):
            i = int(np.argmin(d[:, j]))
            if p.capture_radius is not None and d[i, j] <= p.capture_radius:
                self.events.append(Event(t, step, "capture", (self.uav_names[i], self.target_names[j]),
                                         f"range {d[i, j]:.2f} m"))
                self._neutralise(t, step, int(j), f"captured by {self.uav_names[i]}")
                new.add("capture")
        if p.engage_radius is not None:
            inside = (d < p.engage_radius) & self.active[None, :]
            self._dwell = np.where(inside, self._dwell + dt, 0.0)
            for i, j in zip(*np.nonzero(self._dwell >= p.engage_time - 1e-9)):
                if self.active[j]:
                    self._neutralise(t, step, int(j), f"engaged by {self.uav_names[i]} for {p.engage_time:g} s")
        if p.collision_radius is not None:  # None: independent UAVs, no pair to check
            new |= self._collisions(t, step, uav_pos, p.collision_radius)
        agents = [*zip(self.uav_names, uav_pos),
                  *((n, q) for n, q, a in zip(self.target_names, target_pos, self.active) if a)]
        for name, q in agents:
            if self.arena.contains(q):
                self._outside.discard(name)
            elif name not in self._outside:
                self._outside.add(name)
                self.events.append(Event(t, step, "leave_arena", (name,)))
                new.add("leave_arena")
        if was_active and not self.active.any():
            new.add("all_neutralised")
        return next((c for c in p.stop_on if c in new), None)
