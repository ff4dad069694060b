"""Independent brute-force references for the two-step min-max problems (numpy only).

Nothing here uses the closed forms or the toolkit's formulas: the costs are the
distance sums of thesis (3.13)-(3.15) and (3.20)-(3.23) written out with
positions, the inner problem is a dense grid over the adversary's angle refined
on a finer local grid, feasibility is the constraint formulas (3.9)-(3.11), (3.18) of
``docs/models.md`` evaluated directly, and the outer problem is a dense grid over the control
followed by zoomed local grids around the best cells.
"""
from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

G = 9.81


# ---------------------------------------------------------------------- inner problem
def inner_extreme(cost: Callable[[np.ndarray, np.ndarray], np.ndarray], n_ctrl: int, sign: float,
                  n_theta: int = 48, n_refine: int = 12, rounds: int = 2) -> tuple[np.ndarray, np.ndarray]:
    """``max_theta sign * cost(theta)`` per control: a grid, then ``rounds`` local grids of +-1 cell around the best.

    ``cost(k, theta)`` takes control indices ``k`` (n,) with angles ``theta`` (n, m) and returns (n, m).
    Returns the extreme of ``sign * cost`` and its angle for each of ``n_ctrl`` controls.
    """
    idx = np.arange(n_ctrl)
    theta = np.broadcast_to(2 * np.pi * np.arange(n_theta) / n_theta, (n_ctrl, n_theta))
    vals = sign * cost(idx, theta)
    best = theta[idx, np.argmax(vals, axis=1)]
    h = 2 * np.pi / n_theta
    for _ in range(rounds):
        local = best[:, None] + np.linspace(-h, h, n_refine + 1)[None, :]
        vals = sign * cost(idx, local)
        j = np.argmax(vals, axis=1)
        best = local[idx, j]
        h = 2 * h / n_refine
    return vals[idx, j], best


# ---------------------------------------------------------------------- outer problem
def outer_grid(value: Callable[[np.ndarray], np.ndarray], lb: np.ndarray, ub: np.ndarray,
               n0: int = 25, n_zoom: int = 7, shrink_to: float = 1e-3, n_basins: int = 3,
               max_moves: int = 60) -> tuple[np.ndarray, float]:
    """``argmin value(u)`` over a box: a dense grid, then zoomed grids around the best few basins.

    ``value`` returns ``inf`` where infeasible. Each zoom is an ``n_zoom^2``
    grid of half-width ``1.5 step`` around the incumbent; it moves without
    shrinking while the best point is on the window's border (so it can follow
    a feasible wedge), and halves otherwise, until ``step`` falls below
    ``shrink_to`` times the coarse spacing. Returns the best control and its value.
    """
    axes = [np.linspace(lb[i], ub[i], n0) for i in range(2)]
    uu = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 2)
    vals = value(uu)
    h = (ub - lb) / (n0 - 1)
    centres = []
    order = np.argsort(vals)
    for k in order:
        if not np.isfinite(vals[k]) or len(centres) == n_basins:
            break
        if all(np.any(np.abs(uu[k] - c) > 3 * h) for c in centres):
            centres.append(uu[k])
    best_u, best_v = uu[order[0]], vals[order[0]]
    offsets = np.linspace(-1.5, 1.5, n_zoom)
    border = np.zeros((n_zoom, n_zoom), dtype=bool)
    border[[0, -1], :] = border[:, [0, -1]] = True
    border = border.ravel()
    for c in centres:
        step, moves = h.copy(), 0
        while np.all(step > shrink_to * h) and moves < max_moves:
            axes = [c[i] + step[i] * offsets for i in range(2)]
            grid = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 2)
            v = value(grid)
            k = int(np.argmin(v))
            if v[k] < best_v:
                best_u, best_v = grid[k], v[k]
            if not np.isfinite(v[k]):
                break
            c = grid[k]
            if border[k]:
                moves += 1
            else:
                step = step * 3.0 / (n_zoom - 1)
    return best_u, float(best_v)


# ---------------------------------------------------------------------- physics
def heading_frame(v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unit tangent and left normal of the planar velocity."""
    s = math.hypot(v[0], v[1])
    return np.array([v[0], v[1]]) / s, np.array([-v[1], v[0]]) / s


def target_frame(v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The ground target's heading frame, world-aligned at rest (3.18b-c, GroundTarget.saturate)."""
    if math.hypot(v[0], v[1]) > 1e-6:
        return heading_frame(v)
    return np.array([1.0, 0.0]), np.array([0.0, 1.0])


@dataclass(frozen=True)
class UavLimits:
    """The fixed-wing envelope (3.9)-(3.11) in 2D (None switches a limit off)."""

    v_min: float
    v_max: float
    ux: tuple[float, float]
    uy: tuple[float, float]
    r_min: float | None = None
    bank_max: float | None = math.pi / 4
    turn_rate_max: float | None = None

    def slack(self, v: np.ndarray, u: np.ndarray, dt: float) -> dict[str, np.ndarray]:
        """Slack of each limit (bound minus value, >= 0 when met) for rows of ``u``, m/s or m/s^2."""
        t, n = heading_frame(v)
        a_t, a_n = u @ t, u @ n
        speed_next = np.hypot(v[0] + u[:, 0] * dt, v[1] + u[:, 1] * dt)
        out = {"speed": np.minimum(speed_next - self.v_min, self.v_max - speed_next),
               "box": np.min([a_t - self.ux[0], self.ux[1] - a_t, a_n - self.uy[0], self.uy[1] - a_n], axis=0)}
        s = math.hypot(v[0], v[1])
        if self.r_min is not None:
            r_eff = self.r_min
            if self.bank_max is not None:
                r_eff = max(self.r_min, float(v @ v) / (G * math.tan(self.bank_max)))
            out["curvature"] = s * s / r_eff - np.abs(a_n)  # |a_n| / s^2 <= 1 / r_eff, times s^2
        if self.turn_rate_max is not None:
            out["turn_rate"] = self.turn_rate_max * s - np.abs(a_n)
        return out

    def violation(self, v: np.ndarray, u: np.ndarray, dt: float) -> np.ndarray:
        """Largest violation of each control (rows of ``u``) in natural units (m/s, m/s^2)."""
        return np.maximum(-np.min(list(self.slack(v, u, dt).values()), axis=0), 0.0)

    def frame(self, v: np.ndarray) -> np.ndarray:
        """Rows: the heading-frame axes (tangent, left normal) in world coordinates."""
        return np.array(heading_frame(v))

    def body_box(self) -> tuple[np.ndarray, np.ndarray]:
        """The acceleration box in heading-frame coordinates ``(a_t, a_n)``."""
        return np.array([self.ux[0], self.uy[0]]), np.array([self.ux[1], self.uy[1]])

    def speed_annulus(self, v: np.ndarray, dt: float) -> tuple[np.ndarray, float, float]:
        """Centre (heading frame) and radii of the controls meeting the speed band: ``|v + u dt| = rho dt``."""
        return np.array([-math.hypot(v[0], v[1]) / dt, 0.0]), self.v_min / dt, self.v_max / dt


@dataclass(frozen=True)
class TargetLimits:
    """The ground target's envelope (3.18) in 2D."""

    v_gmax: float
    ax: tuple[float, float]
    ay: tuple[float, float]
    turn_rate_max: float | None = None

    def slack(self, v: np.ndarray, a: np.ndarray, dt: float) -> dict[str, np.ndarray]:
        """Slack of each limit for rows of ``a`` (m/s or m/s^2); the frame is world-aligned at rest."""
        t, n = target_frame(v)
        a_t, a_n = a @ t, a @ n
        speed_next = np.hypot(v[0] + a[:, 0] * dt, v[1] + a[:, 1] * dt)
        out = {"speed": self.v_gmax - speed_next,
               "box": np.min([a_t - self.ax[0], self.ax[1] - a_t, a_n - self.ay[0], self.ay[1] - a_n], axis=0)}
        if self.turn_rate_max is not None:
            out["turn_rate"] = self.turn_rate_max * math.hypot(v[0], v[1]) - np.abs(a_n)
        return out

    def violation(self, v: np.ndarray, a: np.ndarray, dt: float) -> np.ndarray:
        """Largest violation of each control in natural units."""
        return np.maximum(-np.min(list(self.slack(v, a, dt).values()), axis=0), 0.0)

    def frame(self, v: np.ndarray) -> np.ndarray:
        return np.array(target_frame(v))

    def body_box(self) -> tuple[np.ndarray, np.ndarray]:
        return np.array([self.ax[0], self.ay[0]]), np.array([self.ax[1], self.ay[1]])

    def speed_annulus(self, v: np.ndarray, dt: float) -> tuple[np.ndarray, float, float]:
        return np.array([-math.hypot(v[0], v[1]) / dt, 0.0]), 0.0, self.v_gmax / dt


# ---------------------------------------------------------------------- two-step costs
def tracker_cost(p_a, v_a, p_g, v_gmax, dt, model):
    """``cost(u_rows, theta)`` of the tracker: target at ``p_g + v_gmax dt (cos, sin)``."""
    c = v_gmax * dt

    def cost(u: np.ndarray, theta: np.ndarray) -> np.ndarray:
        p_a1 = p_a + v_a * dt
        p_a2 = p_a1 + (v_a + u * dt) * dt  # (n, 2)
        gx = p_g[0] + c * np.cos(theta)
        gy = p_g[1] + c * np.sin(theta)  # (n, m)
        d1 = np.hypot(gx - p_a1[0], gy - p_a1[1])
        d2 = np.hypot(gx - p_a2[:, :1], gy - p_a2[:, 1:])
        return d1**2 + (d2 + c) ** 2 if model == "flee" else d1**2 + d2**2

    return cost


def evader_cost(p_a, p_g, v_g, v_amax, dt, model):
    """``cost(a_rows, theta)`` of the evader: UAV at ``p_a + v_amax dt (cos, sin)``."""
    c = v_amax * dt

    def cost(a: np.ndarray, theta: np.ndarray) -> np.ndarray:
        p_g1 = p_g + v_g * dt
        p_g2 = p_g1 + (v_g + a * dt) * dt
        ax_ = p_a[0] + c * np.cos(theta)
        ay_ = p_a[1] + c * np.sin(theta)
        d1 = np.hypot(p_g1[0] - ax_, p_g1[1] - ay_)
        d2 = np.hypot(p_g2[:, :1] - ax_, p_g2[:, 1:] - ay_)
        return d1**2 + np.maximum(d2 - c, 0.0) ** 2 if model == "flee" else d1**2 + d2**2

    return cost


def minmax(cost, limits, v, dt, sign: float, feas_tol: float = 1e-12) -> tuple[np.ndarray, float]:
    """``argmin_u max_theta sign*cost`` over the feasible controls (sign=+1 tracker, -1 evader).

    Two grid searches, each with straight boundaries on grid lines: in
    heading-frame coordinates ``(a_t, a_n)``, where the acceleration box is
    axis-aligned, and in polar coordinates ``(rho, alpha)`` around the centre
    of the speed band, where its circles are ``rho = const``. The better wins.
    ``feas_tol`` admits grid points on the boundary (box corners) despite rounding.
    Returns the world-frame control and ``max_theta cost`` (tracker) /
    ``min_theta cost`` (evader) there.
    """
    axes = limits.frame(v)
    centre, rho_lo, rho_hi = limits.speed_annulus(v, dt)

    def value_world(u: np.ndarray) -> np.ndarray:
        out = np.full(u.shape[0], np.inf)
        ok = limits.violation(v, u, dt) <= feas_tol
        if ok.any():
            sub = u[ok]
            out[ok] = inner_extreme(lambda k, th: cost(sub[k], th), sub.shape[0], sign)[0]
        return out

    def from_polar(x: np.ndarray) -> np.ndarray:
        return (centre + x[:, :1] * np.column_stack([np.cos(x[:, 1]), np.sin(x[:, 1])])) @ axes

    body, _ = outer_grid(lambda x: value_world(x @ axes), *limits.body_box())
    polar, _ = outer_grid(lambda x: value_world(from_polar(x)), np.array([rho_lo, -math.pi]),
                          np.array([rho_hi, math.pi]))
    # The searches rank controls with a coarse inner extreme, which is biased (a coarse
    # minimum over theta lies above the true one); the answer is valued finely.
    candidates = [body @ axes, from_polar(polar[None])[0]]
    values = [worst_case(cost, u, sign) for u in candidates]
    best = int(np.argmin([sign * v for v in values]))
    return candidates[best], values[best]


def worst_case(cost, u: np.ndarray, sign: float) -> float:
    """``max_theta`` (sign=+1) or ``min_theta`` (sign=-1) of ``cost(u, theta)`` for one control, finely."""
    val, _ = inner_extreme(lambda k, th: cost(np.atleast_2d(u)[k], th), 1, sign, n_theta=720, n_refine=40, rounds=3)
    return float(sign * val[0])


# ---------------------------------------------------------------------- seeded cases
TRACKER_SETS = {
    # speed near the band edges: the speed band binds
    "speed": UavLimits(v_min=10.0, v_max=15.0, ux=(-5.0, 6.0), uy=(-5.0, 5.0)),
    # wide band and box, r_min and the bank-angle fold (r_eff = max(r_min, v^2 / g) at 45 deg)
    "curvature": UavLimits(v_min=10.0, v_max=40.0, ux=(-5.0, 6.0), uy=(-5.0, 5.0), r_min=100.0),
    # a small box inside a wide band
    "box": UavLimits(v_min=5.0, v_max=40.0, ux=(-2.0, 4.0), uy=(-3.0, 3.0)),
}
EVADER_SETS = {
    "speed": TargetLimits(v_gmax=12.5, ax=(-4.0, 6.0), ay=(-4.0, 6.0)),
    "box": TargetLimits(v_gmax=16.7, ax=(-2.0, 4.0), ay=(-2.0, 2.0)),
    "turn_rate": TargetLimits(v_gmax=16.7, ax=(-2.0, 4.0), ay=(-3.0, 3.0), turn_rate_max=0.1),
}
DT, V_GMAX, V_AMAX = 2.0, 10.0, 20.0


@dataclass(frozen=True)
class Case:
    """One seeded planar state and the name of its limit set."""

    limits: str
    p_a: np.ndarray
    v_a: np.ndarray
    p_g: np.ndarray
    v_g: np.ndarray


def unit(angle: float) -> np.ndarray:
    """``(cos, sin)`` of an angle."""
    return np.array([math.cos(angle), math.sin(angle)])


def tracker_cases(n: int, seed: int = 4) -> list[Case]:
    """``n`` UAV states cycling through :data:`TRACKER_SETS`; the target 10-300 m away, any bearing."""
    rng = np.random.default_rng(seed)
    names = list(TRACKER_SETS)
    cases = []
    for i in range(n):
        name = names[i % len(names)]
        lim = TRACKER_SETS[name]
        speed = rng.uniform(lim.v_min, lim.v_max)
        if name == "speed":
            speed = lim.v_min + 0.3 if rng.uniform() < 0.5 else lim.v_max - 0.3
        v_a = speed * unit(rng.uniform(-math.pi, math.pi))
        p_g = rng.uniform(10.0, 300.0) * unit(rng.uniform(-math.pi, math.pi))
        v_g = rng.uniform(0.0, V_GMAX) * unit(rng.uniform(-math.pi, math.pi))
        cases.append(Case(name, np.zeros(2), v_a, p_g, v_g))
    return cases


def evader_cases(n: int, seed: int = 5) -> list[Case]:
    """``n`` target states cycling through :data:`EVADER_SETS`; the UAV 20-300 m away."""
    rng = np.random.default_rng(seed)
    names = list(EVADER_SETS)
    cases = []
    for i in range(n):
        name = names[i % len(names)]
        lim = EVADER_SETS[name]
        speed = lim.v_gmax - rng.uniform(0.0, 1.0) if name == "speed" else rng.uniform(0.5, lim.v_gmax)
        v_g = speed * unit(rng.uniform(-math.pi, math.pi))
        p_a = rng.uniform(20.0, 300.0) * unit(rng.uniform(-math.pi, math.pi))
        v_a = V_AMAX * unit(rng.uniform(-math.pi, math.pi))
        cases.append(Case(name, p_a, v_a, np.zeros(2), v_g))
    return cases


_REFERENCE: dict[tuple, tuple[np.ndarray, float]] = {}


def tracker_reference(case: Case, model: str) -> tuple[np.ndarray, float]:
    """Brute-force ``argmin_u max_theta J`` of a tracker case (cached for the test session)."""
    key = ("tracker", model, case.limits, case.v_a.tobytes(), case.p_g.tobytes())
    if key not in _REFERENCE:
        cost = tracker_cost(case.p_a, case.v_a, case.p_g, V_GMAX, DT, model)
        _REFERENCE[key] = minmax(cost, TRACKER_SETS[case.limits], case.v_a, DT, 1.0)
    return _REFERENCE[key]


def evader_reference(case: Case, model: str) -> tuple[np.ndarray, float]:
    """Brute-force ``argmax_a min_theta J_g`` of an evader case (cached for the test session)."""
    key = ("evader", model, case.limits, case.v_g.tobytes(), case.p_a.tobytes())
    if key not in _REFERENCE:
        cost = evader_cost(case.p_a, case.p_g, case.v_g, V_AMAX, DT, model)
        _REFERENCE[key] = minmax(cost, EVADER_SETS[case.limits], case.v_g, DT, -1.0)
    return _REFERENCE[key]
