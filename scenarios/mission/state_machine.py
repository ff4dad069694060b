"""The countermeasure mission as a steppable state machine (thesis 7.2, 7.5, 7.6)."""
from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from chase.models import _validate as val
from chase.scenarios.mission.events import COMPLETE, LAUNCH, MISS, NEUTRALISED, REACHED_FACILITY, SELECT, MissionEvent
from chase.scenarios.mission.net import MISS as NET_MISS
from chase.scenarios.mission.net import NET, NetProjectile
from chase.scenarios.mission.params import MissionParams
from chase.scenarios.mission.score import decision_scores, select_target

_TIME_TOL = 1e-9  # s: sampled times such as 50 * 0.1 count as 5 s of dwell


class Mission:
    """One UAV against ``n_targets`` intruders: which target to track, and when it is neutralised.

    The mission commits to a target: it selects ``argmin S_i`` (7.5)-(7.6) at
    the first update and again only when the tracked target leaves the mission
    (thesis 7.7: the UAV "maintained tracking of target-1" even when close to
    target-2). Where the thesis re-selects "the target closest to the UAV", the
    full score is re-evaluated on the remaining targets. Only the tracked target
    can be neutralised, by the rules of :class:`MissionParams` (dwell (7.7),
    capture (7.6.1), net projectile (7.6.3)); an intruder within
    ``facility_radius`` of the facility has reached it and leaves the mission
    too. A neutralised target should then fall
    (:func:`chase.scenarios.mission.fall.ballistic_fall`).

    ``update`` is deterministic and does no I/O; the mission keeps only its own
    bookkeeping (flags, dwell timer, the projectile in flight, the log).

    Wiring into a closed loop (every control update, same ``t`` as the plants)::

        mission = Mission(MissionParams(), n_targets=len(targets))
        ...
        j, events = mission.update(t, uav.state, np.stack([q.state for q in targets]))
        obs = Observation(t, 0, uav_pos, uav_vel, target_pos, target_vel,
                          mission.tracked_mask)        # the pursuer sees only target j
        active = mission.active                        # -> target_active log, behaviours
        for i in np.flatnonzero(mission.neutralised):  # instead of the behaviour and plant
            targets[i].state = ballistic_fall(targets[i].state, dt_ctrl)
        if mission.done: stop                          # also a COMPLETE event in `events`

    Parameters
    ----------
    params : MissionParams
    n_targets : int
        Number of intruders (>= 1).
    """

    def __init__(self, params: MissionParams, n_targets: int) -> None:
        if isinstance(n_targets, bool) or not isinstance(n_targets, (int, np.integer)) or n_targets < 1:
            raise ValueError(f"n_targets: must be an integer >= 1, got {n_targets!r}")
        self.params = params
        self.n_targets = int(n_targets)
        self._facility = np.asarray(params.facility, dtype=float)
        self._net = NetProjectile(params.projectile, params.projectile_dt, params.flight_time_max,
                                  params.open_time) if "projectile" in params.rules else None
        self._neutralised = np.zeros(self.n_targets, dtype=bool)
        self._reached = np.zeros(self.n_targets, dtype=bool)
        self._selected: int | None = None
        self._inside_since: float | None = None
        self._reload_until = -np.inf
        self._t: float | None = None
        self._previous: np.ndarray | None = None
        self._log: list[MissionEvent] = []

    # ------------------------------------------------------------------ views
    @property
    def selected(self) -> int | None:
        """The tracked target, ``None`` before the first update and once none is left."""
        return self._selected

    @property
    def active(self) -> np.ndarray:
        """``(n,)`` bool: targets still in the mission (neither neutralised nor at the facility)."""
        return ~(self._neutralised | self._reached)

    @property
    def neutralised(self) -> np.ndarray:
        """``(n,)`` bool: targets neutralised (they fall)."""
        return self._neutralised.copy()

    @property
    def reached(self) -> np.ndarray:
        """``(n,)`` bool: intruders that reached the facility (mission failures)."""
        return self._reached.copy()

    @property
    def tracked_mask(self) -> np.ndarray:
        """``(n,)`` bool, true only at the tracked target (an ``Observation.opponent_active``)."""
        mask = np.zeros(self.n_targets, dtype=bool)
        if self._selected is not None:
            mask[self._selected] = True
        return mask

    @property
    def done(self) -> bool:
        """Whether no target is left in the mission."""
        return not self.active.any()

    @property
    def projectile_state(self) -> np.ndarray | None:
        """``[p, v]`` of the projectile in flight (m, m/s), ``None`` when none flies."""
        return None if self._net is None or self._net.state is None else self._net.state.copy()

    @property
    def events(self) -> tuple[MissionEvent, ...]:
        """Everything logged so far, in order."""
        return tuple(self._log)

    # ------------------------------------------------------------------ step
    def update(self, t: float, uav_state: ArrayLike, target_states: ArrayLike) -> tuple[int | None,
                                                                                       tuple[MissionEvent, ...]]:
        """Advance the mission to time ``t`` with the current true states.

        In order: the projectile in flight is flown from the previous update to
        ``t``; intruders at the facility leave; a target is selected if none is
        tracked; the rules are applied to the tracked target; a new target is
        selected if it left.

        Parameters
        ----------
        t : float
            Time, s, non-decreasing between calls.
        uav_state : array_like, shape (6,)
            UAV ``[p (m), v (m/s)]``.
        target_states : array_like, shape (n, 6)
            Every target's ``[p, v]``, neutralised ones included (ignored).

        Returns
        -------
        selected : int or None
            The target to track now.
        events : tuple of MissionEvent
            What happened in this update (also appended to :attr:`events`).
        """
        t = val.finite("t", t)
        if self._t is not None and t < self._t:
            raise ValueError(f"t: must not decrease, got {t:g} after {self._t:g}")
        uav = val.vector("uav_state", uav_state, 6)
        q = np.asarray(target_states, dtype=float)
        if q.shape != (self.n_targets, 6) or not np.all(np.isfinite(q)):
            raise ValueError(f"target_states: must be a finite ({self.n_targets}, 6) array, got shape {q.shape}")
        events: list[MissionEvent] = []
        # A net in flight was launched at an earlier update, which set _t and _previous.
        if (self._net is not None and self._net.in_flight and self._selected is not None
                and self._t is not None and self._previous is not None):
            j = self._selected
            outcome = self._net.advance(self._previous[j], q[j], t - self._t)
            if outcome == NET:
                self._neutralise(t, j, "net", self._net.range, events)
            elif outcome == NET_MISS:
                self._reload_until = t + self.params.reload_time
                events.append(MissionEvent(t, MISS, j, distance=self._net.range))
        d_facility = np.linalg.norm(q[:, :3] - self._facility, axis=1)
        for i in np.flatnonzero((d_facility <= self.params.facility_radius) & self.active):
            self._reached[i] = True
            events.append(MissionEvent(t, REACHED_FACILITY, int(i), distance=float(d_facility[i])))
            if i == self._selected:
                self._drop_selection()
        self._select(t, uav, q, events)
        if self._selected is not None:
            self._apply_rules(t, self._selected, uav, q, events)
            self._select(t, uav, q, events)
        if self.done and not any(e.kind == COMPLETE for e in self._log):
            events.append(MissionEvent(t, COMPLETE, None))
        self._t, self._previous = t, q.copy()
        self._log.extend(events)
        return self._selected, tuple(events)

    def _drop_selection(self) -> None:
        self._selected, self._inside_since = None, None
        if self._net is not None:
            self._net.cancel()

    def _neutralise(self, t: float, j: int, rule: str, distance: float, events: list[MissionEvent]) -> None:
        self._neutralised[j] = True
        events.append(MissionEvent(t, NEUTRALISED, j, detail=rule, distance=distance))
        self._drop_selection()

    def _select(self, t: float, uav: np.ndarray, q: np.ndarray, events: list[MissionEvent]) -> None:
        if self._selected is not None or self.done:
            return
        scores = decision_scores(uav[:3], q[:, :3], q[:, 3:], self.params, self.active)
        self._selected = select_target(scores)
        events.append(MissionEvent(t, SELECT, self._selected, tuple(float(s) for s in scores)))

    def _apply_rules(self, t: float, j: int, uav: np.ndarray, q: np.ndarray, events: list[MissionEvent]) -> None:
        p = self.params
        d = float(np.linalg.norm(q[j, :3] - uav[:3]))
        if "capture" in p.rules and d <= p.capture_radius:
            self._neutralise(t, j, "capture", d, events)
            return
        if "dwell" in p.rules:
            if d < p.d_eng:
                self._inside_since = t if self._inside_since is None else self._inside_since
                if t - self._inside_since >= p.dwell_time - _TIME_TOL:
                    self._neutralise(t, j, "dwell", d, events)
                    return
            else:
                self._inside_since = None
        if (self._net is not None and not self._net.in_flight and t >= self._reload_until - _TIME_TOL
                and d <= p.projectile.launch_range):
            self._net.launch(uav, q[j])
            events.append(MissionEvent(t, LAUNCH, j, distance=d))
