"""The altitude cost of (6.16) as a short-horizon Opti problem (thesis 6.3.3).

The vertical channel of the UAV is the double integrator ``x = [z, v_z]``
(m, m/s) with control ``u_z`` (m/s^2), discretised by exact zero-order hold over
``N`` stages of ``dt`` seconds. For one UAV (the decentralised form of 6.16's sum
over ``N_u`` UAVs):

``min  sum_{k=1..N} [ (z_d - z_k)^2 + lambda_a m_k + lambda_v v_k^2 ] + w_band sum_k (s_k + s_k^2)``
``s.t. x_0 = [z_a, v_z]``, ``u_lo <= u_k <= u_hi`` (3.7c),
``z_d - h - s_k <= z_k <= z_d + h + s_k``, ``s_k >= 0`` (the band of Fig. 4.1),
``|v_k| <= c_k`` (the FPA limit).

Middle term. As printed, ``m_k = (d^2 - (z_d - z_k)^2) / d^2`` with ``d`` the
UAV-target distance: this equals ``1 - (z_d - z_k)^2 / d^2``, a *reward* for
altitude error, although the text says the term penalises the deviation from
the desired flight-path angle. The FPA that would close the altitude error over
the distance ``d`` has ``sin(sigma) = (z_d - z_k) / d``; penalising it gives
``m_k = (z_d - z_k)^2 / d^2`` (``middle_term="fpa"``, the default). The printed
form stays selectable (``middle_term="printed"``); it is convex only while
``lambda_a < d^2``. ``d`` is held at its current value over the horizon, so the
problem is a convex QP in the decisions.

Band. The band is soft, an exact L1 (plus L2) penalty on the slack ``s_k``:
a UAV outside the band (at start-up, or after the target jumps) still gets a
solution that steers it in as fast as the limits allow. The L1 part makes the
band hold exactly whenever it can be held and ``w_band`` exceeds the band's
multiplier, at most about ``2 (1 + lambda_a / d^2) h N`` (m) for a UAV at the
band's edge: 400-600 with the defaults and ``h = 20 m``, below ``w_band = 1e3``.

FPA limit. ``c_k = max(v_xy tan(sigma_max), |v_z| - a k dt)`` with ``v_xy`` the
current planar speed, held over the horizon, and ``a`` the deceleration the
``u_z`` box allows toward level flight: it is ``v_xy tan(sigma_max)`` whenever the
UAV already satisfies the limit, and otherwise the fastest recovery, so the hard
constraint is always feasible.

Built once with parameters for ``z_a, v_z, z_d, h, v_xy, d``, compiled with
:class:`chase.ocp.nlp.compiled.CompiledOpti`, warm started from the previous solution
shifted by one stage (primal and dual). :func:`altitude_stage_problem` gives the
same problem as a :class:`~chase.ocp.nlp.stage_problem.StageProblem` for the sampling
reference.
"""
from __future__ import annotations

import logging
import math
import time
from typing import Any

import casadi as ca
import numpy as np

from chase.models import _validate as val
from chase.models.discretise import zoh, zoh_matrices
from chase.ocp.altitude.params import AltitudeParams
from chase.ocp.nlp.compiled import CompiledOpti, Raw
from chase.ocp.nlp.layout import Layout
from chase.ocp.nlp.solution import Solution
from chase.ocp.nlp.stage_problem import StageProblem

log = logging.getLogger(__name__)

# The parameter vector of the altitude StageProblem, in the order of AltitudeOCP.solve.
ALTITUDE_LAYOUT = Layout([("z_a", 1), ("v_z", 1), ("z_d", 1), ("h", 1), ("v_xy", 1), ("d", 1)])
# Floor of the UAV-target distance in the middle term, m: keeps 1/d^2 finite
# when the UAV passes over the target at its own altitude (a collision anyway).
D_FLOOR = 1.0


def _stage_cost(z: Any, v: Any, z_d: Any, d: Any, params: AltitudeParams) -> Any:
    """One stage of (6.16): ``(z_d - z)^2 + lambda_a m + lambda_v v^2`` (m^2), see the module docstring."""
    e2 = (z_d - z) ** 2
    dist2 = ca.fmax(d, D_FLOOR) ** 2
    middle = e2 / dist2 if params.middle_term == "fpa" else (dist2 - e2) / dist2
    return e2 + params.lambda_a * middle + params.lambda_v * v**2


def _speed_limit(v_z: Any, v_xy: Any, k: int, params: AltitudeParams) -> Any:
    """``c_k``, the bound on ``|v_z|`` at stage ``k >= 1`` (m/s): the FPA limit, or the fastest recovery to it."""
    lo, hi = params.uz
    decel = ca.if_else(v_z > 0, -lo, hi)
    return ca.fmax(v_xy * math.tan(params.sigma_max), ca.fabs(v_z) - decel * k * params.dt)


class AltitudeOCP:
    """The altitude problem, built once and solved at every step.

    Parameters
    ----------
    params : AltitudeParams

    Examples
    --------
    >>> ocp = AltitudeOCP()
    >>> sol = ocp.solve(50.0, 0.0, z_d=300.0, h=20.0, v_xy=25.0, d=1400.0)   # doctest: +SKIP
    >>> sol.u        # first u_z, shape (1,)                                    # doctest: +SKIP
    """

    def __init__(self, params: AltitudeParams | None = None) -> None:
        self.params = p = params or AltitudeParams()
        N, lo, hi = p.N, p.uz[0], p.uz[1]
        self._F, self._G = zoh_matrices(1, p.dt)
        opti = ca.Opti()
        z_a, v_z, z_d, h, v_xy, d = (opti.parameter() for _ in range(6))
        self._parameters = [z_a, v_z, z_d, h, v_xy, d]
        X, U, decision = [], [], []
        for k in range(N + 1):
            X.append(opti.variable(2))
            decision.append(X[k])
            if k < N:
                U.append(opti.variable())
                decision.append(U[k])
        S = opti.variable(N)
        decision.append(S)
        step = zoh(1)
        self._rows: dict[tuple[str, int], np.ndarray] = {}

        def constrain(group: str, k: int, expr: ca.MX) -> None:
            start = opti.ng
            opti.subject_to(expr)
            self._rows[group, k] = np.arange(start, opti.ng)

        stage_costs = []
        for k in range(N):
            constrain("dynamics", k, X[k + 1] == step(X[k], U[k], p.dt))
            if k == 0:
                constrain("initial", k, X[0] == ca.vertcat(z_a, v_z))
            constrain("input", k, opti.bounded(lo, U[k], hi))
            z, v = X[k + 1][0], X[k + 1][1]
            constrain("band_hi", k, z - z_d - S[k] <= h)
            constrain("band_lo", k, z - z_d + S[k] >= -h)
            constrain("slack", k, S[k] >= 0)
            limit = _speed_limit(v_z, v_xy, k + 1, p)
            constrain("speed", k, opti.bounded(-limit, v, limit))
            stage_costs.append(_stage_cost(z, v, z_d, d, p))
        J = ca.sum1(ca.vertcat(*stage_costs))
        opti.minimize(J + p.w_band * ca.sum1(S + S**2))
        Umat, Xmat = ca.horzcat(*U), ca.horzcat(*X)
        self._compiled = CompiledOpti(opti, self._parameters, decision, [Umat, Xmat, S, J], p.backend)
        self._shift_x = self._primal_shift()
        self._shift_g = self._dual_shift()
        self._previous: Raw | None = None

    def _primal_shift(self) -> np.ndarray:
        """Index map taking the previous flat primal to the shifted guess (stage k <- k + 1)."""
        N, stride = self.params.N, 3
        idx = np.arange(self._compiled.nx)
        for k in range(N - 1):
            idx[k * stride:(k + 1) * stride] = np.arange((k + 1) * stride, (k + 2) * stride)
        idx[(N - 1) * stride:(N - 1) * stride + 2] = np.arange(N * stride, N * stride + 2)
        s0 = N * stride + 2
        idx[s0:s0 + N - 1] = np.arange(s0 + 1, s0 + N)
        return idx

    def _dual_shift(self) -> np.ndarray:
        """Index map for the duals: each constraint group of stage k takes stage k + 1's."""
        idx = np.arange(self._compiled.ng)
        for (group, k), rows in self._rows.items():
            nxt = self._rows.get((group, k + 1))
            if nxt is not None:
                idx[rows] = nxt
        return idx

    def reset(self) -> None:
        """Forget the previous solution: the next solve starts cold."""
        self._previous = None

    def _guess(self, x0: np.ndarray, z_d: float, h: float) -> tuple[np.ndarray, np.ndarray | None]:
        """Primal (and dual) guess: the previous solution shifted, or coasting with feasible slacks."""
        N, stride, lo, hi = self.params.N, 3, *self.params.uz
        prev = self._previous
        if prev is None:
            states, values = [x0], []
            for k in range(N):
                states.append(self._F @ states[k])
                values += [states[k], np.zeros(1)]
            slack = [max(abs(x[0] - z_d) - h, 0.0) for x in states[1:]]
            return self._compiled.pack(values + [states[N], np.array(slack)]), None
        x = prev.x[self._shift_x]
        x_N, u_last = prev.x[N * stride:N * stride + 2], prev.x[(N - 1) * stride + 2]
        x[N * stride:N * stride + 2] = self._F @ x_N + self._G[:, 0] * u_last
        x[:2] = x0
        u = np.arange(N) * stride + 2
        x[u] = np.clip(x[u], lo, hi)
        lam = prev.lam_g[self._shift_g]
        # X_0 enters only the initial condition and the first dynamics row, so
        # stationarity in X_0 fixes the initial multiplier from the shifted dynamics one.
        lam[self._rows["initial", 0]] = self._F.T @ lam[self._rows["dynamics", 0]]
        return x, lam

    def solve(self, z_a: float, v_z: float, *, z_d: float, h: float, v_xy: float, d: float,
              warm_start: bool = True) -> Solution:
        """Solve once, warm started from the previous solution shifted by one stage.

        Parameters
        ----------
        z_a, v_z : float
            UAV altitude (m) and vertical speed (m/s) now.
        z_d : float
            Desired altitude, m (chapter 6: ``z_g + 200``).
        h : float
            Half-width of the band ``z_d +- h``, m (>= 0).
        v_xy : float
            Current planar speed, m/s (>= 0), which sets the FPA limit.
        d : float
            Current UAV-target distance, m (>= 0; floored at ``D_FLOOR``).
        warm_start : bool
            Use the previous solution (if any) as the initial guess.

        Returns
        -------
        Solution
            ``u`` first ``u_z`` (shape (1,)), ``U (N, 1)``, ``X (N + 1, 2)`` of
            ``[z, v_z]``, ``cost`` the objective with the slack penalty;
            ``extra["band_slack"]`` the largest band violation (m) and
            ``extra["altitude_cost"]`` the (6.16) part. Never raises on solver
            failure (``success=False``, last iterate); the next solve then starts cold.
        """
        start = time.perf_counter()
        x0 = np.array([val.finite("z_a", z_a), val.finite("v_z", v_z)])
        values = [x0[0], x0[1], val.finite("z_d", z_d), val.nonnegative("h", h),
                  val.nonnegative("v_xy", v_xy), val.nonnegative("d", d)]
        if not warm_start:
            self.reset()
        x_guess, lam = self._guess(x0, values[2], values[3])
        raw = self._compiled.solve(values, x_guess, lam)
        usable = raw.success and np.all(np.isfinite(raw.x)) and np.all(np.isfinite(raw.lam_g))
        self._previous = raw if usable else None
        if not raw.success:
            log.info("altitude OCP %s failed: %s after %d iterations",
                     self._compiled.backend.name, raw.status, raw.iterations)
        U, X, S = raw.outputs[0].T.copy(), raw.outputs[1].T.copy(), raw.outputs[2].ravel()
        return Solution(u=U[0].copy(), cost=raw.cost, success=raw.success, status=raw.status,
                        iterations=raw.iterations, solve_time=time.perf_counter() - start, U=U, X=X,
                        extra={"band_slack": float(max(S.max(), 0.0)),
                               "altitude_cost": float(raw.outputs[3].item())})


def solve_altitude(z_a: float, v_z: float, *, z_d: float, h: float, v_xy: float, d: float,
                   params: AltitudeParams | None = None) -> Solution:
    """One-shot altitude solve for notebooks: build, solve once from a cold start.

    Parameters are those of :meth:`AltitudeOCP.solve`; ``params`` defaults to
    :class:`AltitudeParams` ``()``.
    """
    return AltitudeOCP(params).solve(z_a, v_z, z_d=z_d, h=h, v_xy=v_xy, d=d)


def altitude_stage_problem(params: AltitudeParams | None = None) -> StageProblem:
    """The altitude problem as a :class:`~chase.ocp.nlp.stage_problem.StageProblem` over the whole plan.

    The control is the plan ``u = [u_0 .. u_{N-1}]`` (m/s^2), the states are
    eliminated (single shooting of the same ZOH), the parameters are
    :data:`ALTITUDE_LAYOUT` and there is no adversary. The band slack is
    minimised out in closed form, ``s_k = max(0, |z_k - z_d| - h)``, so the cost
    at any plan equals :class:`AltitudeOCP`'s objective at its best slacks;
    ``g <= 0`` holds the FPA speed limits and the ``u_z`` box, the same rows as
    the Opti form.
    """
    p_ = params or AltitudeParams()
    N, (lo, hi) = p_.N, p_.uz
    u, w, p = ca.SX.sym("u", N), ca.SX.sym("w", 0), ca.SX.sym("p", ALTITUDE_LAYOUT.size)
    f = ALTITUDE_LAYOUT.split(p)
    step = zoh(1)
    x, J, rows = ca.vertcat(f["z_a"], f["v_z"]), 0, []
    for k in range(N):
        x = step(x, u[k], p_.dt)
        s = ca.fmax(0, ca.fabs(x[0] - f["z_d"]) - f["h"])
        J += _stage_cost(x[0], x[1], f["z_d"], f["d"], p_) + p_.w_band * (s + s**2)
        c = _speed_limit(f["v_z"], f["v_xy"], k + 1, p_)
        rows += [x[1] - c, -x[1] - c]
    cost = ca.Function("altitude_cost", [u, w, p], [J], ["u", "w", "p"], ["J"])
    g = ca.Function("altitude_constraints", [u, p], [ca.vertcat(*rows, lo - u, u - hi)], ["u", "p"], ["g"])
    box = ca.Function("altitude_box", [p], [ca.DM.ones(N) * lo, ca.DM.ones(N) * hi], ["p"], ["u_lb", "u_ub"])
    return StageProblem(name="altitude", nu=N, nw=0, layout=ALTITUDE_LAYOUT, cost=cost, outer="min",
                        inner=None, constraints=g, box=box)
