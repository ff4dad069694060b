"""Minimum-snap piecewise-polynomial trajectories through waypoints, thesis 5.3.4.

Segment ``i`` runs from waypoint ``w_i`` at knot time ``t_i`` to ``w_{i+1}`` at
``t_{i+1} = t_i + T_i`` and is a 7th-order polynomial in the normalised time
``s = (t - t_i) / T_i`` (normalising keeps the linear system well conditioned
whatever the durations), one per axis. The coefficients solve the
equality-constrained QP (Mellinger and Kumar, the thesis' reference [368])::

    minimise    sum_i  integral_{t_i}^{t_{i+1}} |d^4 p / dt^4|^2 dt
    subject to  p_i(t_i) = w_i,  p_i(t_{i+1}) = w_{i+1}            (waypoints)
                p', p'', p''' = 0 at t_0 and t_n                    (rest at the ends)
                d^j p_{i-1} = d^j p_i at t_i,  j = 1..4             (continuity to snap)

through its KKT system, one factorisation for the three axes. The optimum is
then continuous up to the 6th derivative (the natural conditions of the
calculus of variations), which the tests check as a certificate of optimality.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from chase.models._validate import positive, vector

ORDER = 7  # polynomial degree: the Euler-Lagrange equation of snap is p^(8) = 0
N_COEFF = ORDER + 1
REST_ORDER = 3  # velocity, acceleration and jerk vanish at the two ends
CONTINUITY_ORDER = 4  # derivatives 1..4 imposed equal at interior knots


def _falling(k: np.ndarray, j: int) -> np.ndarray:
    """``k! / (k - j)!`` for ``k >= j``, else 0: the factor of ``d^j s^k / ds^j``."""
    k = np.asarray(k)
    out = np.ones(k.shape)
    for m in range(j):
        out = out * (k - m)
    return np.where(k >= j, out, 0.0)


_K = np.arange(N_COEFF)


def _cost_matrix() -> np.ndarray:
    """``H`` with ``integral_0^1 (d^4 p / ds^4)^2 ds = c^T H c``, shape (8, 8)."""
    f = _falling(_K, 4)
    denom = np.add.outer(_K, _K) - 7  # integral of s^(k-4) s^(l-4); f vanishes where denom <= 0
    return np.outer(f, f) / np.where(denom > 0, denom, 1)


_H = _cost_matrix()


def _end_rows(j: int) -> tuple[np.ndarray, np.ndarray]:
    """Rows giving ``d^j p / ds^j`` at ``s = 0`` and ``s = 1``."""
    at1 = _falling(_K, j)
    at0 = np.where(_K == j, at1, 0.0)
    return at0, at1


@dataclass(frozen=True, eq=False)
class Trajectory:
    """A piecewise 7th-order polynomial trajectory in 3D.

    Attributes
    ----------
    waypoints : numpy.ndarray, shape (n + 1, 3)
        Positions at the knots, m.
    knots : numpy.ndarray, shape (n + 1,)
        Knot times from 0, s.
    coeffs : numpy.ndarray, shape (n, 8, 3)
        Coefficients of ``s^0..s^7`` per segment and axis, ``s`` normalised time.

    Before ``t = 0`` and after :attr:`duration` the vehicle rests at the first
    and last waypoint.
    """

    waypoints: np.ndarray
    knots: np.ndarray
    coeffs: np.ndarray

    def __post_init__(self) -> None:
        for name in ("waypoints", "knots", "coeffs"):
            getattr(self, name).flags.writeable = False

    @property
    def duration(self) -> float:
        """Total time, s."""
        return float(self.knots[-1])

    @property
    def durations(self) -> np.ndarray:
        """Segment durations ``T_i``, s."""
        return np.diff(self.knots)

    def derivative(self, t: ArrayLike, order: int) -> np.ndarray:
        """``d^order p / dt^order`` at times ``t``: shape ``t.shape + (3,)``, m/s^order."""
        if not isinstance(order, (int, np.integer)) or not 0 <= order <= ORDER:
            raise ValueError(f"order: must be an integer in [0, {ORDER}], got {order!r}")
        t = np.asarray(t, dtype=float)
        flat = t.reshape(-1)
        seg = np.clip(np.searchsorted(self.knots, flat, side="right") - 1, 0, len(self.durations) - 1)
        dur = self.durations[seg]
        s = np.clip((flat - self.knots[seg]) / dur, 0.0, 1.0)
        power = np.clip(_K - order, 0, None)
        basis = _falling(_K, order) * s[:, None] ** power / dur[:, None] ** order
        out = np.einsum("mk,mkd->md", basis, self.coeffs[seg])
        if order > 0:
            out[(flat < 0.0) | (flat > self.duration)] = 0.0
        return out.reshape(t.shape + (3,))

    def eval(self, t: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Position, velocity, acceleration and jerk at ``t`` (s), each ``t.shape + (3,)``."""
        return self.derivative(t, 0), self.derivative(t, 1), self.derivative(t, 2), self.derivative(t, 3)

    def snap_cost(self) -> float:
        """The objective ``integral |d^4 p / dt^4|^2 dt`` summed over the axes, m^2/s^7."""
        per_segment = np.einsum("nkd,kl,nld->n", self.coeffs, _H, self.coeffs)
        return float(np.sum(per_segment / self.durations**7))


def allocate_durations(waypoints: np.ndarray, speed: float, accel: float = 2.0) -> np.ndarray:
    """Segment durations (s) for a mean cruise ``speed`` (m/s) along the waypoint polygon.

    ``T_i = |w_{i+1} - w_i| / speed``, and the first and last segments get
    ``speed / accel`` more to start and stop: twice the ramp time of a
    trapezoidal profile of acceleration ``accel`` (m/s^2), since the smooth
    rest-to-rest polynomial ramps more gently. Without it the end segments
    must reach cruise speed within ``T_0`` and peak well above ``accel``.
    """
    speed, accel = positive("speed", speed), positive("accel", accel)
    lengths = np.linalg.norm(np.diff(waypoints, axis=0), axis=1)
    if np.any(lengths <= 0.0):
        bad = int(np.argmin(lengths))
        raise ValueError(f"waypoints: consecutive waypoints {bad} and {bad + 1} coincide; give durations instead")
    durations = lengths / speed
    durations[0] += speed / accel
    durations[-1] += speed / accel
    return durations


def min_snap(waypoints: ArrayLike, durations: ArrayLike | None = None, speed: float = 1.0,
             accel: float = 2.0) -> Trajectory:
    """Minimum-snap trajectory through ``waypoints``, at rest at both ends.

    Parameters
    ----------
    waypoints : array_like, shape (n + 1, 3)
        Positions to pass through, m; ``n >= 1``.
    durations : array_like, shape (n,), optional
        Segment durations, s. By default :func:`allocate_durations`.
    speed, accel : float
        Cruise speed (m/s) and start/stop acceleration (m/s^2) of the default
        time allocation; unused when ``durations`` is given.
    """
    w = np.array(waypoints, dtype=float)
    if w.ndim != 2 or w.shape[1] != 3 or w.shape[0] < 2:
        raise ValueError(f"waypoints: must have shape (n + 1, 3) with n >= 1, got {w.shape}")
    if not np.all(np.isfinite(w)):
        raise ValueError("waypoints: must be finite")
    n = w.shape[0] - 1
    if durations is None:
        dur = allocate_durations(w, speed, accel)
    else:
        dur = vector("durations", durations, n)
        for i, value in enumerate(dur):
            positive(f"durations[{i}]", value)

    n_var = N_COEFF * n
    rows, rhs = [], []

    def row(entries: dict[int, np.ndarray]) -> np.ndarray:
        r = np.zeros(n_var)
        for seg, coeff in entries.items():
            r[seg * N_COEFF:(seg + 1) * N_COEFF] += coeff
        return r

    at0_pos, at1_pos = _end_rows(0)
    for i in range(n):
        rows += [row({i: at0_pos}), row({i: at1_pos})]
        rhs += [w[i], w[i + 1]]
    for j in range(1, REST_ORDER + 1):
        at0, at1 = _end_rows(j)
        rows += [row({0: at0}), row({n - 1: at1})]
        rhs += [np.zeros(3), np.zeros(3)]
    for i in range(1, n):
        for j in range(1, CONTINUITY_ORDER + 1):
            at0, at1 = _end_rows(j)
            # Scaled by T_{i-1}^j: the derivatives in physical time are d^j/ds^j / T^j.
            rows.append(row({i - 1: at1, i: -((dur[i - 1] / dur[i]) ** j) * at0}))
            rhs.append(np.zeros(3))
    a, b = np.array(rows), np.array(rhs)

    q = np.zeros((n_var, n_var))
    for i in range(n):
        sl = slice(i * N_COEFF, (i + 1) * N_COEFF)
        q[sl, sl] = _H / dur[i] ** 7
    q /= np.max(np.abs(q))  # the minimiser does not change; the KKT matrix balances
    m = a.shape[0]
    kkt = np.block([[q, a.T], [a, np.zeros((m, m))]])
    sol = np.linalg.solve(kkt, np.vstack([np.zeros((n_var, 3)), b]))
    coeffs = sol[:n_var].reshape(n, N_COEFF, 3)
    return Trajectory(waypoints=w, knots=np.concatenate([[0.0], np.cumsum(dur)]), coeffs=coeffs)


def _polyline(vertices: np.ndarray, subdivide: int) -> np.ndarray:
    """``vertices`` with ``subdivide - 1`` evenly spaced points inserted in each edge.

    More points along an edge keep the smooth trajectory closer to the straight edge.
    """
    if not isinstance(subdivide, (int, np.integer)) or subdivide < 1:
        raise ValueError(f"subdivide: must be an integer >= 1, got {subdivide!r}")
    frac = np.arange(subdivide) / subdivide
    edges = vertices[:-1, None, :] + frac[None, :, None] * np.diff(vertices, axis=0)[:, None, :]
    return np.vstack([edges.reshape(-1, 3), vertices[-1:]])


def helix(centre: ArrayLike = (0.0, 0.0, 0.0), radius: float = 5.0, height: float = 5.0, turns: float = 2.0,
          speed: float = 2.0, points_per_turn: int = 8, accel: float = 2.0) -> Trajectory:
    """Helix about the vertical through ``centre`` (m), counter-clockwise from
    ``centre + [radius, 0, 0]``, climbing ``height`` (m, negative descends) over
    ``turns`` turns, through ``points_per_turn`` waypoints a turn; cruise speed m/s."""
    c = vector("centre", centre, 3)
    radius, turns = positive("radius", radius), positive("turns", turns)
    if not isinstance(points_per_turn, (int, np.integer)) or points_per_turn < 4:
        raise ValueError(f"points_per_turn: must be an integer >= 4, got {points_per_turn!r}")
    n = max(1, int(round(turns * points_per_turn)))
    frac = np.arange(n + 1) / n
    angle = 2.0 * np.pi * turns * frac
    offsets = np.column_stack([radius * np.cos(angle), radius * np.sin(angle), float(height) * frac])
    return min_snap(c + offsets, speed=speed, accel=accel)


def circle(centre: ArrayLike = (0.0, 0.0, 0.0), radius: float = 5.0, speed: float = 2.0, points: int = 8,
           accel: float = 2.0) -> Trajectory:
    """One horizontal lap of radius ``radius`` (m) about ``centre``, from
    ``centre + [radius, 0, 0]``: the flat one-turn :func:`helix`."""
    return helix(centre, radius, 0.0, 1.0, speed, points, accel)


def diamond(centre: ArrayLike = (0.0, 0.0, 0.0), size: float = 5.0, height: float = 0.0, speed: float = 2.0,
            subdivide: int = 1, accel: float = 2.0) -> Trajectory:
    """One lap of the square turned 45 degrees with vertices ``size`` (m) from
    ``centre`` on the x and y axes, from ``centre + [size, 0, 0]`` counter-clockwise,
    climbing ``height`` (m) evenly over the lap; cruise speed m/s."""
    c = vector("centre", centre, 3)
    size = positive("size", size)
    unit = np.array([[1, 0, 0], [0, 1, 0], [-1, 0, 0], [0, -1, 0], [1, 0, 0]], dtype=float)
    vertices = c + size * unit + np.outer(np.arange(5) / 4.0, [0.0, 0.0, float(height)])
    return min_snap(_polyline(vertices, subdivide), speed=speed, accel=accel)


def rectangle(centre: ArrayLike = (0.0, 0.0, 0.0), width: float = 10.0, length: float = 6.0, speed: float = 2.0,
              subdivide: int = 1, accel: float = 2.0) -> Trajectory:
    """One horizontal lap of a ``width`` (x, m) by ``length`` (y, m) rectangle about
    ``centre``, from the corner ``centre + [width/2, -length/2, 0]`` counter-clockwise."""
    c = vector("centre", centre, 3)
    hx, hy = 0.5 * positive("width", width), 0.5 * positive("length", length)
    corners = np.array([[hx, -hy, 0], [hx, hy, 0], [-hx, hy, 0], [-hx, -hy, 0], [hx, -hy, 0]], dtype=float)
    return min_snap(_polyline(c + corners, subdivide), speed=speed, accel=accel)


def line(start: ArrayLike, end: ArrayLike, speed: float = 1.0, segments: int = 1, accel: float = 2.0) -> Trajectory:
    """Rest-to-rest straight line from ``start`` to ``end`` (m) through
    ``segments - 1`` evenly spaced interior waypoints; cruise speed m/s."""
    vertices = np.vstack([vector("start", start, 3), vector("end", end, 3)])
    return min_snap(_polyline(vertices, segments), speed=speed, accel=accel)
