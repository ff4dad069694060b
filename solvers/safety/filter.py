"""A minimally invasive QP safety filter over the UAVs' commands (the hard separations of thesis 6.6.1).

Given the commands ``u_des_i`` of ``N`` controlled UAVs, it returns the
commands closest to them that keep, over the next ``steps`` control steps of
``dt`` seconds (the command held), every pair of controlled UAVs at least
``d_min_uav`` apart, every controlled UAV at least ``d_min_uav`` from each
uncontrolled UAV (teammates filtering themselves, at their broadcast
velocities) and ``d_min_target`` from each target (at constant velocity), and
each command inside the UAV's acceleration box:

``min_{u, s}  1/2 sum_i |u_i - u_des_i|^2 + sum_r (rho s_r + s_r^2 / 2)``
``s.t.  n_r . (u_i - u_j) + s_r >= b_r``, ``s_r >= 0``  (one row per pair and check time)
``      ux_lo <= a_t(u_i) <= ux_hi``, ``an_lo <= a_n(u_i) <= an_hi``, ``uz_lo <= u_iz <= uz_hi``

Linearised separation. With the command held, the separation of a pair at
``tau = k dt`` is ``delta(tau) = delta_0 + delta_v tau + tau^2/2 (u_i - u_j)``
(``u_j = 0`` for an obstacle). At ``u = u_des`` it is ``delta*``, with unit
vector ``n = delta* / |delta*|``; since ``|delta| >= n . delta``, the half-space
``n . delta(tau) >= d`` lies inside the true constraint ``|delta(tau)| >= d``,
so the linear rows are *conservative*: a command that satisfies them keeps
the true separation. Divided by ``tau^2 / 2`` they read, in m/s^2,
``n . (u_i - u_j) >= (d - |delta*|) / (tau^2/2) + n . (u_des_i - u_des_j)``.

Soft rows. A separation that the box cannot restore in time would make the QP
infeasible; the slack ``s_r`` with the exact penalty ``rho`` (far above any
multiplier, which is of the size of the command change, m/s^2) keeps it
solvable: whenever the rows can hold, they hold exactly.

Box. The heading-frame box of (3.9b-c), (3.7c), with the normal limit
narrowed by the curvature, bank and turn-rate limits
(:meth:`chase.models.FixedWing.normal_accel_limit`), and the tangential limits
narrowed so that the command held over the look-ahead ``T = steps dt`` keeps
the planar speed ``s`` in the band to first order, ``(v_min - s)/T <= a_t <=
(v_max - s)/T`` (the normal component changes the speed only at second
order): linear in ``u`` at the current velocity. Without the band a UAV at
``v_min`` would be "allowed" a braking the plant cannot fly, and the rows
would be kept with a command that is never applied.

Shortcut. When the desired commands clipped to the box (the projection onto
it, per UAV in its heading frame) already satisfy every separation row, they
are the QP's solution (the projection onto the box, with zero slack, minimises
every term), and OSQP is not called.

OSQP is set up once with a fixed sparsity pattern; each call updates ``q``,
the values of ``A`` and the bounds, warm starts from the previous primal-dual
solution and solves. Never raises on solver failure: the result then carries
``success=False`` and the box-clipped desired commands.
"""
from __future__ import annotations

import logging
import time
from dataclasses import dataclass

import numpy as np
import osqp
import scipy.sparse as sp
from numpy.typing import ArrayLike

from chase.models import kinematics as kin
from chase.models.fixed_wing import FixedWing
from chase.solvers.params import SafetyFilterParams

log = logging.getLogger(__name__)

# A separation shorter than this (m) has no direction; the row then pushes along x.
_EPS = 1e-9
# Curvature of the slack penalty, 1/(m/s^2): rho s + s^2 / 2 keeps the penalty
# exact (its slope at s = 0 is rho) and makes the QP strongly convex, which cuts
# OSQP's iterations several-fold against a purely linear slack cost.
_SLACK_CURVATURE = 1.0


@dataclass(frozen=True)
class FilterResult:
    """Outcome of one filter call.

    Attributes
    ----------
    u : numpy.ndarray
        Filtered commands ``(N, dim)``, m/s^2.
    changed : numpy.ndarray
        ``|u_i - u_des_i|`` per UAV, m/s^2.
    slack : float
        Largest separation-row slack, m/s^2; positive when a separation could
        not be restored within the box over the look-ahead.
    active : int
        Separation rows holding with equality (or violated).
    success : bool
        OSQP solved the QP.
    status : str
        OSQP's status.
    iterations : int
        OSQP iterations.
    solve_time : float
        Wall time, s.
    """

    u: np.ndarray
    changed: np.ndarray
    slack: float
    active: int
    success: bool
    status: str
    iterations: int
    solve_time: float


def _states(name: str, value: ArrayLike | None, n: int, dim: int) -> np.ndarray:
    """``value`` as a finite ``(n, dim)`` array; ``None`` stands for ``n = 0`` rows."""
    arr = np.zeros((0, dim)) if value is None else np.asarray(value, dtype=float)
    if arr.size == 0 and n == 0:
        return np.zeros((0, dim))
    if arr.shape != (n, dim) or not np.all(np.isfinite(arr)):
        raise ValueError(f"{name}: must be a finite array of shape ({n}, {dim}), got shape {arr.shape}")
    return arr


class SafetyFilter:
    """The QP safety filter for ``n_uav`` controlled UAVs, built once.

    Parameters
    ----------
    n_uav : int
        Controlled UAVs (``>= 1``; 1 for a UAV filtering its own command).
    n_target : int
        Targets to keep ``d_min_target`` from (``>= 0``).
    n_other : int
        Uncontrolled UAVs to keep ``d_min_uav`` from (``>= 0``), e.g. teammates
        at their broadcast states in a decentralised filter.
    params : SafetyFilterParams
    """

    def __init__(self, n_uav: int, n_target: int = 0, n_other: int = 0,
                 params: SafetyFilterParams | None = None) -> None:
        for name, value, lo in (("n_uav", n_uav, 1), ("n_target", n_target, 0), ("n_other", n_other, 0)):
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < lo:
                raise ValueError(f"{name}: must be an integer >= {lo}, got {value!r}")
        self.params = p = params or SafetyFilterParams()
        self.model = FixedWing(p.uav)
        self.n_uav, self.n_target, self.n_other = int(n_uav), int(n_target), int(n_other)
        self.dim = d = p.uav.dim
        N = self.n_uav
        # Separation pairs (i, j, kind): j a controlled UAV index, or an obstacle index.
        pairs = [(i, j, "uav") for i in range(N) for j in range(i + 1, N)]
        pairs += [(i, k, "other") for i in range(N) for k in range(self.n_other)]
        pairs += [(i, k, "target") for i in range(N) for k in range(self.n_target)]
        self._pairs = pairs
        self._pair_i = np.array([a for a, _, _ in pairs], dtype=int)
        self._pair_j = np.array([b for _, b, _ in pairs], dtype=int)
        self._pair_kind = np.array([("uav", "other", "target").index(k) for _, _, k in pairs], dtype=int)
        self.taus = p.dt * np.arange(1, p.steps + 1)
        self.n_sep = len(pairs) * p.steps
        self.n_box = N * d
        nu = N * d
        self.nx = nu + self.n_sep

        rows, cols = [], []
        for i in range(N):  # heading-frame box: a 2x2 rotation block (and u_z)
            for a in range(2):
                for b in range(2):
                    rows.append(i * d + a)
                    cols.append(i * d + b)
            if d == 3:
                rows.append(i * d + 2)
                cols.append(i * d + 2)
        for r in range(self.n_sep):
            i, j, kind = pairs[r % len(pairs)]
            row = self.n_box + r
            owners = (i, j) if kind == "uav" else (i,)
            for k in owners:
                rows += [row] * d
                cols += [k * d + c for c in range(d)]
            rows.append(row)
            cols.append(nu + r)
        for r in range(self.n_sep):
            rows.append(self.n_box + self.n_sep + r)
            cols.append(nu + r)
        self._nnz = len(rows)
        self.n_rows = self.n_box + 2 * self.n_sep
        # Each entry's position in CSC storage, so A's values can be updated in our order.
        ids = sp.coo_matrix((np.arange(1, self._nnz + 1, dtype=float), (rows, cols)),
                            shape=(self.n_rows, self.nx)).tocsc()
        self._order = ids.data.astype(int) - 1
        self._A = sp.csc_matrix((np.ones(self._nnz), ids.indices.copy(), ids.indptr.copy()),
                                shape=(self.n_rows, self.nx))
        P = sp.diags(np.r_[np.ones(nu), np.full(self.n_sep, _SLACK_CURVATURE)], format="csc")
        self._q = np.r_[np.zeros(nu), np.full(self.n_sep, p.penalty)]
        self._l = np.r_[np.full(self.n_box, -1.0), np.zeros(2 * self.n_sep)]
        self._u = np.r_[np.full(self.n_box, 1.0), np.full(2 * self.n_sep, np.inf)]
        self._solver = osqp.OSQP()
        # rho = 10 (OSQP's default 0.1) and the moderate penalty: a quarter of the ADMM iterations
        # on the closed loops of chapter 6, with the same polished solutions.
        self._solver.setup(P, self._q, self._A, self._l, self._u, verbose=False, polishing=True, rho=10.0,
                           eps_abs=p.eps, eps_rel=p.eps, max_iter=p.max_iter, warm_starting=True)
        self._previous: tuple[np.ndarray, np.ndarray] | None = None

    def reset(self) -> None:
        """Forget the previous solution: the next call starts cold."""
        self._previous = None

    # ------------------------------------------------------------------ data
    def _box(self, vel: np.ndarray) -> tuple[list[float], np.ndarray, np.ndarray]:
        """Values of the box rows in entry order, and their bounds."""
        prm = self.params.uav
        horizon = self.params.steps * self.params.dt
        values, lo, hi = [], [], []
        for v in vel:
            s = max(float(np.hypot(v[0], v[1])), kin.SPEED_EPS)
            c, sn = v[0] / s, v[1] / s
            values += [c, sn, -sn, c] + ([1.0] if self.dim == 3 else [])
            n_lim = self.model.normal_accel_limit(v)
            # Outside the band (never after a plant step) the interval shrinks to the bound nearest to it.
            t_lo = min(max(prm.ux[0], (prm.v_min - s) / horizon), prm.ux[1])
            t_hi = max(min(prm.ux[1], (prm.v_max - s) / horizon), t_lo)
            lo += [t_lo, max(prm.uy[0], -n_lim)] + ([prm.uz[0]] if self.dim == 3 else [])
            hi += [t_hi, min(prm.uy[1], n_lim)] + ([prm.uz[1]] if self.dim == 3 else [])
        return values, np.array(lo), np.array(hi)

    def _separation(self, pos: np.ndarray, vel: np.ndarray, u_des: np.ndarray, obstacles: dict[str, tuple],
                    target_mask: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Values of the separation rows in entry order, and their lower bounds (``-inf``: row off).

        Vectorised over pairs and check times; rows run check time by check time, pairs within.
        """
        p, d = self.params, self.dim
        i, j, kind = self._pair_i, self._pair_j, self._pair_kind
        uav = kind == 0
        # Per pair: relative position, velocity and desired command, and the distance to keep.
        q = np.zeros((len(i), d))
        w = np.zeros((len(i), d))
        d_min = np.full(len(i), p.d_min_uav)
        for code, name in ((1, "other"), (2, "target")):
            rows = kind == code
            if rows.any():
                q_all, w_all, dist_min = obstacles[name]
                q[rows], w[rows], d_min[rows] = q_all[j[rows]], w_all[j[rows]], dist_min
        q[uav], w[uav] = pos[j[uav]], vel[j[uav]]
        du = u_des[i].copy()
        du[uav] -= u_des[j[uav]]
        dp, dv = pos[i] - q, vel[i] - w
        tau = self.taus[:, None, None]
        half = 0.5 * self.taus[:, None] ** 2
        delta = dp[None] + dv[None] * tau + 0.5 * tau**2 * du[None]
        dist = np.linalg.norm(delta, axis=2)
        n = np.where(dist[..., None] > _EPS, delta / np.where(dist > _EPS, dist, 1.0)[..., None],
                     np.eye(d)[0])
        lower = (d_min[None] - dist) / half + np.einsum("spk,pk->sp", n, du)
        on = np.ones(len(i), dtype=bool)
        targets = kind == 2
        on[targets] = target_mask[i[targets], j[targets]]
        lower = np.where(on[None], lower, -np.inf)
        entries = np.concatenate([n, -n, np.ones(dist.shape + (1,))], axis=2)
        keep = np.ones(entries.shape[1:], dtype=bool)
        keep[~uav, d:2 * d] = False  # an obstacle row has no second UAV
        values = entries[:, keep].ravel() if entries.size else np.zeros(0)
        return np.r_[values, np.ones(self.n_sep)], lower.ravel()

    # ------------------------------------------------------------------ solve
    def filter(self, uav_pos: ArrayLike, uav_vel: ArrayLike, u_des: ArrayLike,
               target_pos: ArrayLike | None = None, target_vel: ArrayLike | None = None,
               other_pos: ArrayLike | None = None, other_vel: ArrayLike | None = None, *,
               target_mask: ArrayLike | None = None, warm_start: bool = True) -> FilterResult:
        """The safe commands closest to ``u_des``.

        Parameters
        ----------
        uav_pos, uav_vel, u_des : array_like
            Controlled UAVs' positions (m), velocities (m/s) and desired
            commands (m/s^2), ``(n_uav, dim)``.
        target_pos, target_vel : array_like, optional
            ``(n_target, dim)``; targets move at constant velocity over the look-ahead.
        other_pos, other_vel : array_like, optional
            ``(n_other, dim)``; uncontrolled UAVs, also at constant velocity.
        target_mask : array_like of bool, optional
            ``(n_uav, n_target)``: which UAV-target separations to keep (all
            if omitted); e.g. off for a neutralised target, or for the target
            a UAV is sent to intercept.
        warm_start : bool
            Start from the previous call's primal-dual solution.

        Returns
        -------
        FilterResult
        """
        start = time.perf_counter()
        N, d = self.n_uav, self.dim
        pos, vel = _states("uav_pos", uav_pos, N, d), _states("uav_vel", uav_vel, N, d)
        ud = _states("u_des", u_des, N, d)
        obstacles = {"target": (_states("target_pos", target_pos, self.n_target, d),
                                _states("target_vel", target_vel, self.n_target, d), self.params.d_min_target),
                     "other": (_states("other_pos", other_pos, self.n_other, d),
                               _states("other_vel", other_vel, self.n_other, d), self.params.d_min_uav)}
        mask = np.ones((N, self.n_target), dtype=bool) if target_mask is None else np.asarray(target_mask, dtype=bool)
        if mask.shape != (N, self.n_target):
            raise ValueError(f"target_mask: must have shape ({N}, {self.n_target}), got {mask.shape}")
        box_values, box_lo, box_hi = self._box(vel)
        sep_values, sep_lo = self._separation(pos, vel, ud, obstacles, mask)
        values = np.r_[box_values, sep_values]
        rows = self._A.copy()
        rows.data = values[self._order]
        clipped = self._clip(ud, vel)
        if np.all(self._residual(rows, clipped, np.zeros(self.n_sep), sep_lo) >= 0.0):
            self._previous = None
            return FilterResult(u=clipped, changed=np.linalg.norm(clipped - ud, axis=1), slack=0.0, active=0,
                                success=True, status="box projection safe", iterations=0,
                                solve_time=time.perf_counter() - start)
        self._q[:N * d] = -ud.ravel()
        self._l[:self.n_box], self._u[:self.n_box] = box_lo, box_hi
        self._l[self.n_box:self.n_box + self.n_sep] = sep_lo
        self._solver.update(q=self._q, l=self._l, u=self._u, Ax=values[self._order])
        if warm_start and self._previous is not None:
            self._solver.warm_start(x=self._previous[0], y=self._previous[1])
        else:
            self._solver.warm_start(x=np.r_[ud.ravel(), np.zeros(self.n_sep)], y=np.zeros(self.n_rows))
        res = self._solver.solve(raise_error=False)
        success = res.info.status_val == osqp.SolverStatus.OSQP_SOLVED
        x = np.asarray(res.x, dtype=float)
        if success and np.all(np.isfinite(x)):
            self._previous = (x.copy(), np.asarray(res.y, dtype=float).copy())
            u = x[:N * d].reshape(N, d)
            slack = np.maximum(x[N * d:], 0.0)
        else:
            log.warning("safety filter: OSQP %s after %d iterations; returning the clipped commands",
                        res.info.status, res.info.iter)
            self._previous = None
            success = False
            u = clipped
            slack = np.zeros(self.n_sep)
        residual = self._residual(rows, u, slack, sep_lo)
        on = np.isfinite(sep_lo)
        active = int(np.sum(on & (residual <= 1e-6 * (1.0 + np.abs(np.where(on, sep_lo, 0.0))))))
        return FilterResult(u=u, changed=np.linalg.norm(u - ud, axis=1),
                            slack=float(slack.max()) if slack.size else 0.0, active=active, success=success,
                            status=str(res.info.status), iterations=int(res.info.iter),
                            solve_time=time.perf_counter() - start)

    def _residual(self, rows: sp.csc_matrix, u: np.ndarray, slack: np.ndarray, sep_lo: np.ndarray) -> np.ndarray:
        """``n . (u_i - u_j) - b`` of every separation row (the slack's share excluded), m/s^2."""
        return (rows @ np.r_[u.ravel(), slack])[self.n_box:self.n_box + self.n_sep] - slack - sep_lo

    def _clip(self, u_des: np.ndarray, vel: np.ndarray) -> np.ndarray:
        """The desired commands clipped to each UAV's heading-frame box (the fallback)."""
        _, lo, hi = self._box(vel)
        out = u_des.copy()
        d = self.dim
        for i, v in enumerate(vel):
            s = max(float(np.hypot(v[0], v[1])), kin.SPEED_EPS)
            rot = np.array([[v[0], v[1]], [-v[1], v[0]]]) / s  # world -> heading frame
            body = np.clip(rot @ u_des[i, :2], lo[i * d:i * d + 2], hi[i * d:i * d + 2])
            out[i, :2] = rot.T @ body
            if d == 3:
                out[i, 2] = np.clip(u_des[i, 2], lo[i * d + 2], hi[i * d + 2])
        return out
