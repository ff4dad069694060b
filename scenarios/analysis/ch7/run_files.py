"""Metrics and files of a chapter 7 mission run (thesis 7.6, eq. 7.20).

:func:`mission_summary` adds to ``metrics.json`` (flat ``name -> number or
string``):

- (7.20) from :func:`chase.scenarios.analysis.ch7.metrics.mission_metrics`: ``s_utot``,
  ``s_qtot`` (m), ``eps_f``, ``d_rel`` (m), ``t_tot`` (s), ``p_met`` (1/s), and
  ``targetN.t_neutralised`` (s from the start, NaN if never);
- the outcome: ``mission_complete`` (1 when every target was neutralised),
  ``duration_capped`` (1 when the run stopped at its ``duration`` cap, 0 when
  it ended otherwise: the mission completed, a collision, the arena left),
  ``targets_neutralised``, ``targets_reached_facility``, ``t_mission`` (s, NaN
  if the run ended first), ``facility_dist_min`` (m, the closest any target in
  the mission came to the facility);
- the order: ``selection_order`` and ``neutralised_order`` (target indices,
  comma-separated), ``neutralised_by`` (the rules, same order) and
  ``neutralised_in_order`` (1 when every target was neutralised in the order of
  their indices, target-1 first as in the thesis' 7.6.1-7.6.2 sequence, else 0;
  :func:`in_index_order`);
- the net projectile: ``net_launches``, ``net_hits``, ``net_misses``,
  ``net_success_rate`` (hits per launch), ``net_hit_range_max`` (m, the
  largest range at which a net deployed) and, for the shots that missed, the
  closest approach seen at the plant samples: ``net_miss_distance_min``,
  ``_mean``, ``_max`` (m) and ``net_miss_distances`` (all of them, comma-separated).

:func:`write_events` writes ``events.json``: the engine's events and the
mission's log, each ``select`` with every target's decision score (7.5).
"""
from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from chase.scenarios.analysis.ch7.metrics import mission_metrics
from chase.scenarios.mission.events import COMPLETE, LAUNCH, MISS, NEUTRALISED, REACHED_FACILITY, SELECT
from chase.scenarios.mission.loop import MissionLog
from chase.scenarios.sim.engine import ClosedLoopResult


def _joined(values: list[Any]) -> str:
    return ",".join(str(v) for v in values)


def mission_log(result: ClosedLoopResult) -> MissionLog:
    """The ``mission`` log of a run with a chapter 7 mission (``ValueError`` for any other run)."""
    log = result.extensions.get("mission")
    if log is None:
        raise ValueError("result: has no mission log")
    return log


def shots(result: ClosedLoopResult) -> list[tuple[int, int, float, str]]:
    """``(launch sample, target, closest range in m, outcome)`` of every projectile launch, in order.

    The target is the one tracked at launch; the outcome is what the mission
    logged when the flight ended: ``"net"``, ``"miss"``, or ``""`` when it was
    cut short (its target left the mission otherwise, or the run ended). The
    closest range is taken at the plant samples of the flight, so for a hit it
    may be above the deployment range (the net deploys between samples); for a
    miss it is an upper bound of the true closest approach, which is above the
    deployment range.
    """
    log = mission_log(result)
    # Time and target of each launch (a launch always names its target).
    launches = [(e.t, e.target) for e in log.events if e.kind == LAUNCH and e.target is not None]
    out = []
    for n, (t_launch, j) in enumerate(launches):
        samples = np.flatnonzero(log.shot == n)
        r = np.linalg.norm(log.projectile_pos[samples] - result.target_pos[samples, j], axis=1)
        end = launches[n + 1][0] if n + 1 < len(launches) else math.inf
        outcome = next((e for e in log.events if t_launch < e.t <= end and e.target == j
                        and (e.kind == MISS or (e.kind == NEUTRALISED and e.detail == "net"))), None)
        label = "" if outcome is None else "miss" if outcome.kind == MISS else "net"
        out.append((int(samples[0]) if samples.size else _sample(result, t_launch), j,
                    float(r.min()) if r.size else math.nan, label))
    return out


def in_index_order(order: list[int], n_q: int) -> int:
    """1 when ``order`` (the neutralised targets' indices, in time) is ``0, 1, ..., n_q - 1``, else 0 (a flag)."""
    return int(n_q > 0 and list(order) == list(range(n_q)))


def _sample(result: ClosedLoopResult, t: float) -> int:
    return int(round((t - float(result.t[0])) / result.dt_sim))


def _facility_distance(result: ClosedLoopResult, facility: np.ndarray) -> float:
    d = np.linalg.norm(result.target_pos - facility, axis=2)
    d = np.where(result.target_active, d, np.inf)
    return float(d.min()) if np.isfinite(d).any() else math.nan


def chapter7_metrics(scenario: Any, result: ClosedLoopResult) -> dict[str, float | str]:
    """:func:`mission_summary` of a run with a chapter 7 mission; nothing for any other run."""
    return mission_summary(result) if "mission" in result.extensions else {}


def mission_summary(result: ClosedLoopResult) -> dict[str, float | str]:
    """The mission's metrics (module docstring) of a one-UAV run whose ``mission`` log is set."""
    log = mission_log(result)
    out: dict[str, float | str] = dict(mission_metrics(result.t, result.uav_pos[:, 0], result.target_pos,
                                                       log.tracked, log.neutralised).as_dict())
    events = log.events
    neutralised = [e for e in events if e.kind == NEUTRALISED]
    complete = [e.t for e in events if e.kind == COMPLETE]
    n_q = len(result.target_names)
    out.update(
        mission_complete=int(len(neutralised) == n_q),
        duration_capped=int(result.termination == "duration"),
        targets_neutralised=len(neutralised),
        targets_reached_facility=sum(e.kind == REACHED_FACILITY for e in events),
        t_mission=complete[0] - float(result.t[0]) if complete else math.nan,
        facility_dist_min=_facility_distance(result, np.asarray(log.facility, dtype=float)),
        selection_order=_joined([e.target for e in events if e.kind == SELECT and e.target is not None]),
        neutralised_order=_joined([e.target for e in neutralised]),
        neutralised_in_order=in_index_order([-1 if e.target is None else e.target for e in neutralised], n_q),
        neutralised_by=_joined([e.detail for e in neutralised]),
    )
    launches = sum(e.kind == LAUNCH for e in events)
    hits = [e.distance for e in neutralised if e.detail == "net"]
    misses = sum(e.kind == MISS for e in events)
    out.update(net_launches=launches, net_hits=len(hits), net_misses=misses,
               net_success_rate=len(hits) / launches if launches else math.nan,
               net_hit_range_max=max(hits) if hits else math.nan)
    missed = [r for _, _, r, outcome in shots(result) if outcome == MISS]
    out.update(net_miss_distance_min=min(missed) if missed else math.nan,
               net_miss_distance_mean=float(np.mean(missed)) if missed else math.nan,
               net_miss_distance_max=max(missed) if missed else math.nan,
               net_miss_distances=_joined([f"{r:.2f}" for r in missed]))
    return out


def events_table(result: ClosedLoopResult) -> dict[str, Any]:
    """The engine's events and the mission's log as JSON data (non-finite numbers as null)."""
    def number(x: float) -> float | None:
        return float(x) if math.isfinite(x) else None

    names = list(result.target_names)
    table: dict[str, Any] = {
        "events": [{"t": e.t, "step": e.step, "kind": e.kind, "agents": list(e.agents), "detail": e.detail}
                   for e in result.events],
    }
    if "mission" in result.extensions:
        table["mission"] = [{
            "t": e.t, "kind": e.kind, "target": None if e.target is None else names[e.target],
            "scores": {n: number(s) for n, s in zip(names, e.scores)} if e.scores else None,
            "detail": e.detail, "distance": number(e.distance),
        } for e in result.extensions["mission"].events]
    return table


def write_events(folder: Path, result: ClosedLoopResult) -> Path:
    """Write ``folder/events.json`` (:func:`events_table`)."""
    path = Path(folder) / "events.json"
    path.write_text(json.dumps(events_table(result), indent=2, allow_nan=False) + "\n")
    return path
