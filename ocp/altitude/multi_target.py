"""UAV altitude for tracking a target cluster (thesis 6.4.2, eqs. 6.17-6.29, Algorithm 3).

One UAV picks its vertical acceleration ``a_z`` so that, at the end of the
look-ahead ``T``, its altitude ``h = z + v_z T + a_z T^2 / 2`` balances the
view of every target against image quality (6.29):

``min_{a_z}  J_h = (J_x + J_rho) / 2``   s.t. ``h_min <= h <= h_max`` (6.17), ``uz_lo <= a_z <= uz_hi``

With ``band_checks = n > 1`` the band also holds at ``tau = T/n, 2T/n, ...``
along the look-ahead (each point with its own slack) (the held ``a_z`` traces a parabola that may leave the
band between now and ``T``): a UAV climbing into the band then brakes in
time instead of overshooting it, which a weak vertical box (a small
``uz``) otherwise makes it do by tens of metres.

- Verticality (6.21): ``J_rho = tan^2(rho) / tan^2(rho_lim)`` with ``rho`` the
  largest off-vertical angle from the UAV to any target, ``tan^2(rho_k) =
  l_k^2 / dz_k^2`` (``l_k`` horizontal distance, ``dz_k = h - z_k``). The max
  is exact, by an epigraph variable ``t >= tan^2(rho_k)`` for every target.
- Optical range (6.27)-(6.28): ``J_x = e_x (d - h_min)^2 / (f_c - p_rlim h_min)^2``,
  ``e_x = p_rlim^2``, ``p_rmax = f_c / h_min``, ``p_rlim = p_rmax / 30``, with
  ``d`` the distance to the cluster centre.

Reading. ``h_min`` enters (6.28) against a distance, so it is read as the
minimum *height above the cluster*, ``h_min - h_c`` (``h_c`` the cluster's
altitude, thesis 6.6.2: ``h_min = h_c + 50``); likewise ``p_rmax = f_c /
(h_min - h_c)``. The horizontal geometry is the UAV's current one, ``p_xy``:
Algorithm 3 measures ``rho`` and ``d`` from the UAV's state, and only ``h``
depends on ``a_z``. (Projected straight ahead, ``p_xy + v_xy T``, a fixed wing
circling the cluster at 5 m/s is 35-48 m from the centre after ``T = 10 s``
instead of 8-18 m, and the logged ``J_h`` of ch6-swarm, the analogue of Fig.
6.9, then ranked the UAVs by that projection: 0.027, 0.034, 0.045 for 50,
60, 70 mm, against 0.009, 0.005, 0.003 at their actual positions.)

Focal length. With ``p_rlim = p_rmax / 30`` and each UAV's own ``p_rmax =
f_c / h_min``, ``p_rlim h_min = f_c / 30`` and ``J_x = ((d - h_min) / (29
h_min))^2``: the focal length cancels, so the three cameras of 6.6.2 would
fly one altitude law, against the thesis' result (6.6.2, Fig. 6.9: the focal
length changes each UAV's cost and altitude) and (6.22)'s optical range
``d / f_c``. Algorithm 3 takes ``p_rlim`` as one input for the team (item 4,
"maximum allowable projection ratio"), beside the per-UAV ``f_ci`` (item 7),
so the team's calibration is one constant: ``p_rlim = p_rmax / 30`` with
``p_rmax = f_ref / h_min`` of one reference lens ``f_ref`` (``[team.altitude]``
uses the team's longest, the largest projection ratio). Then ``J_x = ((d -
h_min) / (f_c / p_rlim - h_min))^2``: ``f_c / p_rlim`` is the camera's largest
admissible distance, so a longer lens pays less for the same distance (half
the ``J_x`` of the 50 mm lens for the 70 mm one at ``h_min = 50 m``), the
direction of 6.6.2. ``f_ref = None`` keeps the cancelling per-UAV reading; a
fixed ``p_rlim`` is selectable too.

The band is soft, with an exact L1 (plus L2) penalty on a slack (as
:mod:`chase.ocp.altitude.problem`), so a UAV outside it still gets the fastest recovery.
Built once with parameters for the state, the targets (a fixed number of
slots, unused ones masked), the centre and the band; compiled with
:class:`chase.ocp.nlp.compiled.CompiledOpti`; warm started from the previous solution.
"""
from __future__ import annotations

import logging
import math
import time

import casadi as ca
import numpy as np
from numpy.typing import ArrayLike

from chase.models import _validate as val
from chase.ocp.altitude.params import MultiTargetAltitudeParams
from chase.ocp.nlp.compiled import CompiledOpti, Raw
from chase.ocp.nlp.solution import Solution

log = logging.getLogger(__name__)

# IPOPT's tolerances are absolute; J_h is of order 1e-4..1 with a curvature of
# order 1e-6 per (m/s^2)^2, so the objective is scaled up for the solver.
_OBJ_SCALE = 1e4


class MultiTargetAltitude:
    """The multi-target altitude problem of one UAV, built once, solved at every update.

    Parameters
    ----------
    params : MultiTargetAltitudeParams
    """

    def __init__(self, params: MultiTargetAltitudeParams | None = None) -> None:
        self.params = p = params or MultiTargetAltitudeParams()
        n, T = p.n_targets, p.lookahead
        opti = ca.Opti()
        z, v_z = opti.parameter(), opti.parameter()
        xy = opti.parameter(2)
        targets, mask = opti.parameter(3, n), opti.parameter(n)
        centre, h_min, h_max, p_rlim = opti.parameter(3), opti.parameter(), opti.parameter(), opti.parameter()
        self._parameters = [z, v_z, xy, targets, mask, centre, h_min, h_max, p_rlim]
        a_z, t, s = opti.variable(), opti.variable(), opti.variable(p.band_checks)
        h = z + v_z * T + 0.5 * a_z * T**2
        l2 = ca.sum1((ca.repmat(xy, 1, n) - targets[:2, :]) ** 2).T
        dz2 = (h - targets[2, :].T) ** 2 + p.dz_floor**2
        opti.subject_to(opti.bounded(p.uz[0], a_z, p.uz[1]))
        opti.subject_to(mask * l2 / dz2 <= t)
        opti.subject_to(t >= 0)
        taus = T * np.arange(1, p.band_checks + 1) / p.band_checks
        h_along = z + v_z * ca.DM(taus) + 0.5 * a_z * ca.DM(taus**2)
        opti.subject_to(h_along - h_max - s <= 0)
        opti.subject_to(h_min - h_along - s <= 0)
        opti.subject_to(s >= 0)
        height = h_min - centre[2]
        d = ca.sqrt(ca.sumsqr(ca.vertcat(xy, h) - centre))
        j_rho = t / math.tan(p.rho_lim) ** 2
        j_x = p_rlim**2 * (d - height) ** 2 / (p.f_c - p_rlim * height) ** 2
        j_h = 0.5 * (j_x + j_rho)
        opti.minimize(_OBJ_SCALE * (j_h + p.w_band * ca.sum1(s + s**2)))
        self._compiled = CompiledOpti(opti, self._parameters, [a_z, t, s], [a_z, h, j_h, j_x, j_rho, ca.mmax(s), t],
                                      p.backend)
        self._previous: Raw | None = None

    def reset(self) -> None:
        """Forget the previous solution: the next solve starts cold."""
        self._previous = None

    def p_rlim(self, height: float) -> float:
        """``p_rlim``: the fixed constant, or ``p_rmax / pr_ratio`` with ``p_rmax = f / height`` (6.27), m^-1 x m.

        ``f`` is the team's reference lens ``f_ref`` when given (one calibration for the team), else this
        UAV's own ``f_c`` (then ``f_c`` cancels out of ``J_x``); ``height`` is ``h_min`` above the cluster, m.
        """
        p = self.params
        if p.p_rlim is not None:
            return p.p_rlim
        return (p.f_ref if p.f_ref is not None else p.f_c) / height / p.pr_ratio

    def solve(self, uav_pos: ArrayLike, uav_vel: ArrayLike, targets: ArrayLike, *, h_min: float, h_max: float,
              centre: ArrayLike | None = None, warm_start: bool = True) -> Solution:
        """The vertical acceleration for one update; never raises on solver failure.

        Parameters
        ----------
        uav_pos, uav_vel : array_like
            ``(3,)``, m and m/s.
        targets : array_like
            ``(k, 3)`` target positions, ``1 <= k <= n_targets``, m.
        h_min, h_max : float
            The altitude band (6.17), m, with ``centre[2] < h_min < h_max``.
        centre : array_like, optional
            Cluster centre ``(C_x, C_y, h_c)``, m: pass the hull centroid of
            :func:`chase.scenarios.team.cluster.cluster_geometry` and the cluster
            altitude for the thesis' polygon centre; the mean target position
            if omitted.
        warm_start : bool
            Start from the previous solution.

        Returns
        -------
        Solution
            ``u`` = ``[a_z]`` (m/s^2), ``cost`` = ``J_h``; ``extra``: ``h`` (the
            altitude at the end of the look-ahead, m), ``J_x``, ``J_rho``,
            ``rho`` (largest off-vertical angle there, rad), ``band_slack`` (m).
        """
        start = time.perf_counter()
        p = self.params
        pos, vel = val.vector("uav_pos", uav_pos, 3), val.vector("uav_vel", uav_vel, 3)
        q = np.asarray(targets, dtype=float)
        if q.ndim != 2 or q.shape[1] != 3 or not 1 <= q.shape[0] <= p.n_targets or not np.all(np.isfinite(q)):
            raise ValueError(f"targets: must be a finite (k, 3) array with 1 <= k <= {p.n_targets}, got {q.shape}")
        c = q.mean(axis=0) if centre is None else val.vector("centre", centre, 3)
        lo, hi = val.finite("h_min", h_min), val.finite("h_max", h_max)
        if lo <= c[2]:
            raise ValueError(f"h_min: must exceed the cluster altitude {c[2]:g} (6.17), got {lo:g}")
        if hi <= lo:
            raise ValueError(f"h_max: must exceed h_min ({lo:g}), got {hi:g}")
        slots = np.zeros((3, p.n_targets))
        slots[:, :q.shape[0]] = q.T
        slots[:, q.shape[0]:] = q[:1].T  # masked slots repeat a real target (keeps dz finite)
        mask = np.zeros(p.n_targets)
        mask[:q.shape[0]] = 1.0
        xy = pos[:2]  # the UAV's horizontal position now (Algorithm 3); the look-ahead acts on h only
        values = [pos[2], vel[2], xy, slots, mask, c, lo, hi, self.p_rlim(lo - c[2])]
        if not warm_start:
            self.reset()
        if self._previous is None:
            raw = self._compiled.solve(values, self._cold_guess(pos[2], vel[2], xy, q, lo, hi))
        else:
            raw = self._compiled.solve(values, self._previous.x, self._previous.lam_g)
        usable = raw.success and np.all(np.isfinite(raw.x)) and np.all(np.isfinite(raw.lam_g))
        self._previous = raw if usable else None
        if not raw.success:
            log.info("multi-target altitude %s failed: %s after %d iterations",
                     self._compiled.backend.name, raw.status, raw.iterations)
        a_z, h, j_h, j_x, j_rho, s, t = (float(o.item()) for o in raw.outputs)
        return Solution(u=np.array([a_z]), cost=j_h, success=raw.success, status=raw.status,
                        iterations=raw.iterations, solve_time=time.perf_counter() - start,
                        extra={"h": h, "J_x": j_x, "J_rho": j_rho, "rho": math.atan(math.sqrt(max(t, 0.0))),
                               "band_slack": max(s, 0.0)})

    def _cold_guess(self, z: float, v_z: float, xy: np.ndarray, q: np.ndarray, lo: float, hi: float) -> np.ndarray:
        """Coasting, with the slack and the epigraph variable that make it feasible."""
        p = self.params
        h = z + v_z * p.lookahead
        l2 = np.sum((q[:, :2] - xy) ** 2, axis=1)
        t = float(np.max(l2 / ((h - q[:, 2]) ** 2 + p.dz_floor**2)))
        along = z + v_z * p.lookahead * np.arange(1, p.band_checks + 1) / p.band_checks
        s = np.maximum(0.0, np.maximum(lo - along, along - hi))
        return self._compiled.pack([0.0, t, s])
