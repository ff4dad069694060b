"""The adversary's best reply: a unit direction maximising ``phi(u, ., p)``.

Used where the inner problem of a :class:`~chase.ocp.nlp.stage_problem.StageProblem`
has no closed form (``target_model="flee"``): by the exchange loop of
:mod:`chase.ocp.nlp.minmax_nlp` and to report the true worst case of a control. A dense
grid of directions (a uniform circle, a Fibonacci sphere) finds the basin,
Newton's method on a local chart ``e(xi) = (e0 + T xi)/|e0 + T xi|`` (``T`` an
orthonormal tangent basis at the best grid point ``e0``) polishes it.
"""
from __future__ import annotations

import math

import casadi as ca
import numpy as np

from chase.ocp.nlp.stage_problem import StageProblem

_GOLDEN_ANGLE = math.pi * (3.0 - math.sqrt(5.0))


def directions(nw: int, n: int) -> np.ndarray:
    """``n`` unit directions, rows of an ``(n, nw)`` array.

    ``nw = 2``: ``theta_k = 2 pi k / n``; ``nw = 3``: the Fibonacci sphere
    (near-uniform, spacing about ``sqrt(4 pi / n)`` rad).
    """
    if nw == 2:
        theta = 2 * np.pi * np.arange(n) / n
        return np.column_stack([np.cos(theta), np.sin(theta)])
    if nw == 3:
        z = 1 - (2 * np.arange(n) + 1) / n
        rho = np.sqrt(1 - z**2)
        phi = _GOLDEN_ANGLE * np.arange(n)
        return np.column_stack([rho * np.cos(phi), rho * np.sin(phi), z])
    raise ValueError(f"nw: must be 2 or 3, got {nw!r}")


def spacing(nw: int, n: int) -> float:
    """Typical angle between neighbouring grid directions, rad."""
    return 2 * np.pi / n if nw == 2 else math.sqrt(4 * np.pi / n)


def tangent_basis(e: np.ndarray) -> np.ndarray:
    """Orthonormal tangent bases at unit directions ``e`` (rows): ``(n, nw, nw - 1)``."""
    e = np.atleast_2d(e)
    if e.shape[1] == 2:
        return np.stack([-e[:, 1], e[:, 0]], axis=1)[:, :, None]
    # Cross with the world axis least aligned with e, then complete the triad.
    axis = np.eye(3)[np.argmin(np.abs(e), axis=1)]
    t1 = np.cross(e, axis)
    t1 /= np.linalg.norm(t1, axis=1, keepdims=True)
    t2 = np.cross(e, t1)
    return np.stack([t1, t2], axis=2)


class AdversarySearch:
    """``max_{|w| = 1} phi(u, w, p)`` with ``phi = sign * cost`` of a stage problem.

    Parameters
    ----------
    problem : StageProblem
        With an adversary (``nw`` 2 or 3).
    n_dense : int
        Grid size of the global search.
    newton_iter : int
        Newton iterations of the polish.
    """

    def __init__(self, problem: StageProblem, n_dense: int, newton_iter: int = 12) -> None:
        if problem.nw == 0:
            raise ValueError(f"problem: {problem.name!r} has no adversary to search")
        self.problem, self.newton_iter = problem, newton_iter
        nw, k = problem.nw, problem.nw - 1
        self.grid = directions(nw, n_dense)
        self.step_max = spacing(nw, n_dense)
        xi, e0, t = ca.SX.sym("xi", k), ca.SX.sym("e0", nw), ca.SX.sym("T", nw, k)
        u, p = ca.SX.sym("u", problem.nu), ca.SX.sym("p", problem.layout.size)
        d = e0 + t @ xi
        phi = problem.sign * problem.cost(u, d / ca.norm_2(d), p)
        hess, grad = ca.hessian(phi, xi)
        self._chart = ca.Function("adversary_chart", [xi, e0, t, u, p], [phi, grad, hess])

    def worst(self, u: np.ndarray, p: np.ndarray, *, polish: bool = True) -> tuple[np.ndarray, np.ndarray]:
        """Best reply to each control (rows of ``u``): ``(phi_max (n,), w (n, nw))``.

        Without ``polish`` only the grid is searched (a slight under-estimate, for screening).
        """
        u = np.atleast_2d(np.asarray(u, dtype=float))
        n, k = u.shape[0], self.problem.nw - 1
        values = self.problem.phi_batch(u, self.grid, p)
        best = np.argmax(values, axis=1)
        e0 = self.grid[best]
        if not polish:
            return values[np.arange(n), best], e0
        basis = tangent_basis(e0)
        t_flat = basis.transpose(1, 0, 2).reshape(self.problem.nw, n * k)
        xi = np.zeros((k, n))

        fixed = [ca.DM(e0.T), ca.DM(t_flat), ca.DM(u.T), ca.DM(np.asarray(p, dtype=float))]

        def chart(x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
            f, g, h = self._chart(ca.DM(x), *fixed)
            return (np.asarray(f).ravel(), np.asarray(g).reshape(k, n),
                    np.asarray(h).reshape(k, n, k, order="F").transpose(1, 0, 2))

        f, g, h = chart(xi)
        for _ in range(self.newton_iter):
            step = self._newton_step(g, h)
            if np.max(np.abs(step)) < 1e-12:
                break
            moved = np.zeros(n, dtype=bool)
            for _ in range(8):
                trial = xi + step
                f_trial = chart(trial)[0]
                better = (f_trial > f) & ~moved
                xi[:, better] = trial[:, better]
                f[better] = f_trial[better]
                moved |= better
                if moved.all():
                    break
                step[:, ~moved] *= 0.5
            if not moved.any():
                break
            f, g, h = chart(xi)
        d = e0 + np.einsum("nij,jn->ni", basis, xi)
        return f, d / np.linalg.norm(d, axis=1, keepdims=True)

    def _newton_step(self, g: np.ndarray, h: np.ndarray) -> np.ndarray:
        """Newton ascent step where the chart Hessian is negative definite, else a gradient step, capped."""
        k = g.shape[0]
        concave = np.all(np.linalg.eigvalsh(h) < 0, axis=1)
        safe_h = np.where(concave[:, None, None], h, -np.eye(k))
        newton = -np.linalg.solve(safe_h, g.T[:, :, None])[:, :, 0].T
        norm = np.linalg.norm(g, axis=0)
        ascent = g / np.maximum(norm, 1e-300) * self.step_max
        step = np.where(concave, newton, ascent)
        lengths = np.linalg.norm(step, axis=0)
        return step * np.minimum(1.0, self.step_max / np.maximum(lengths, 1e-300))
