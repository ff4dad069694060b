"""Chapter 7 mission metrics, thesis eq. (7.20) and Table 7.1, on logged arrays (pure numpy).

Sample ``k`` is time ``t_k``; the interval ``[t_k, t_{k+1})`` is charged to the
target tracked at sample ``k`` (``tracked[k]``, ``-1`` when none), as the
engine holds a decision until the next update. Then

- ``s_utot = sum_k |p_u(k+1) - p_u(k)|``, the UAV's path length (7.20a), m;
- ``s_qtot = sum_k |p_q(k+1) - p_q(k)|`` of the target tracked on each
  interval (7.20b: "the total path length of the tracked target trajectory
  cumulatively"), m;
- ``eps_f = s_qtot / s_utot`` (7.20c);
- ``d_rel``, the mean UAV-to-tracked-target distance (7.20d), m: the
  trapezoidal integral over the tracked intervals divided by their total
  length. (7.20d) divides by ``t_tot``; the two agree when the run stops at the
  last neutralisation, as the mission's does, and ours is not diluted by
  samples after it (which the thesis plots as distance zero, 7.7);
- ``t_tot = t_last - t_0``, s;
- ``p_met = s_utot / (eps_f t_tot d_rel)`` (7.20e), 1/s;
- the time of each neutralisation from the start, s (NaN if never).

Undefined ratios (a UAV that never moved, no tracked target) are NaN.

Table 7.1 is not internally consistent, so its numbers cannot be reproduced,
only the direction of its comparison: its ``eps_f`` column is not
``d_qtot / d_utot`` (947.6 / 957.2 = 0.99, not 0.65; 700.5 / 800.2 = 0.88, not
0.80), and its ``p_met`` column follows from none of the other columns
(957.2 / (0.65 * 101 * 33.3) = 0.44, not 0.49; 800.2 / (0.80 * 85 * 28.7) = 0.41,
not 0.65; with ``eps_f`` recomputed from the distances, 0.29 and 0.37).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike


@dataclass(frozen=True)
class MissionMetrics:
    """The (7.20) indices of one mission run; see the module docstring for the definitions.

    Attributes
    ----------
    s_utot, s_qtot : float
        UAV and tracked-target path lengths, m.
    eps_f : float
        Efficiency factor ``s_qtot / s_utot``.
    d_rel : float
        Mean UAV-to-tracked-target distance, m.
    t_tot : float
        Duration, s.
    p_met : float
        Performance metric ``s_utot / (eps_f t_tot d_rel)``, 1/s.
    t_neutralised : tuple of float
        Per target, time from the start to its neutralisation, s (NaN if never).
    """

    s_utot: float
    s_qtot: float
    eps_f: float
    d_rel: float
    t_tot: float
    p_met: float
    t_neutralised: tuple[float, ...]

    def as_dict(self) -> dict[str, float]:
        """Flat ``name -> number`` for ``metrics.json``; ``targetN.t_neutralised`` per target."""
        out = {name: getattr(self, name) for name in ("s_utot", "s_qtot", "eps_f", "d_rel", "t_tot", "p_met")}
        out.update({f"target{i}.t_neutralised": t for i, t in enumerate(self.t_neutralised)})
        return out


def _ratio(num: float, den: float) -> float:
    return num / den if den > 0.0 and math.isfinite(den) and math.isfinite(num) else math.nan


def mission_metrics(t: ArrayLike, uav_pos: ArrayLike, target_pos: ArrayLike, tracked: ArrayLike,
                    neutralised: ArrayLike | None = None) -> MissionMetrics:
    """The (7.20) metrics of one UAV's mission from its logged arrays.

    Parameters
    ----------
    t : array_like, shape (T,)
        Sample times, s, increasing, ``T >= 2``.
    uav_pos : array_like, shape (T, 3) or (T, 1, 3)
        UAV positions, m (the engine's ``uav_pos`` with one UAV).
    target_pos : array_like, shape (T, Nq, 3)
        Target positions, m.
    tracked : array_like of int, shape (T,)
        Target tracked on ``[t_k, t_{k+1})``, ``-1`` for none (e.g. the
        ``selected`` of :meth:`chase.scenarios.mission.Mission.update`).
    neutralised : array_like of bool, shape (T, Nq), optional
        Whether each target is neutralised at each sample; without it the
        neutralisation times are NaN.

    Returns
    -------
    MissionMetrics
    """
    t = np.asarray(t, dtype=float)
    if t.ndim != 1 or t.size < 2 or not np.all(np.diff(t) > 0):
        raise ValueError(f"t: must be an increasing (T,) array with T >= 2, got shape {t.shape}")
    T = t.size
    p_u = np.asarray(uav_pos, dtype=float)
    if p_u.shape == (T, 1, 3):
        p_u = p_u[:, 0]
    if p_u.shape != (T, 3):
        raise ValueError(f"uav_pos: must have shape ({T}, 3) or ({T}, 1, 3), got {p_u.shape}")
    p_q = np.asarray(target_pos, dtype=float)
    if p_q.ndim != 3 or p_q.shape[0] != T or p_q.shape[2] != 3:
        raise ValueError(f"target_pos: must have shape ({T}, Nq, 3), got {p_q.shape}")
    n_q = p_q.shape[1]
    j = np.asarray(tracked)
    if j.shape != (T,) or not np.issubdtype(j.dtype, np.integer) or np.any((j < -1) | (j >= n_q)):
        got = f"shape {j.shape}, dtype {j.dtype}" + (f", range [{j.min()}, {j.max()}]" if j.size else "")
        raise ValueError(f"tracked: must be a ({T},) integer array with entries in [-1, {n_q}), got {got}")

    s_utot = float(np.linalg.norm(np.diff(p_u, axis=0), axis=1).sum())
    k = np.flatnonzero(j[:-1] >= 0)
    q0, q1 = p_q[k, j[k]], p_q[k + 1, j[k]]
    s_qtot = float(np.linalg.norm(q1 - q0, axis=1).sum())
    d0, d1 = np.linalg.norm(p_u[k] - q0, axis=1), np.linalg.norm(p_u[k + 1] - q1, axis=1)
    h = t[k + 1] - t[k]
    d_rel = _ratio(float(np.sum(0.5 * (d0 + d1) * h)), float(h.sum()))
    t_tot = float(t[-1] - t[0])
    eps_f = _ratio(s_qtot, s_utot)
    p_met = _ratio(s_utot, eps_f * t_tot * d_rel)

    times = [math.nan] * n_q
    if neutralised is not None:
        flags = np.asarray(neutralised, dtype=bool)
        if flags.shape != (T, n_q):
            raise ValueError(f"neutralised: must have shape ({T}, {n_q}), got {flags.shape}")
        for i in range(n_q):
            hits = np.flatnonzero(flags[:, i])
            if hits.size:
                times[i] = float(t[hits[0]] - t[0])
    return MissionMetrics(s_utot, s_qtot, eps_f, d_rel, t_tot, p_met, tuple(times))
