"""Two-step pursuit-evasion costs of thesis chapter 3, written once for CasADi and numpy.

Every function takes vectors with the spatial components along axis 0, so the
same formula evaluates a CasADi column (``(d, 1)`` SX/MX, inside Opti and
Functions) or a broadcast numpy batch (``(d, n, 1)`` controls against
``(d, 1, m)`` adversary directions, in the sampling reference and in plots).
``xp`` is the module supplying ``sqrt`` and ``fmax`` (``casadi`` or ``numpy``).

Tracker (thesis 3.12-3.15), Euler prediction with interval ``dt``:
``p_a1 = p_a + v_a dt``, ``v_a1 = v_a + u dt``, ``p_a2 = p_a1 + v_a1 dt``;
the target reaches ``p_g1 = p_g + c e`` with ``|e| = 1``, ``c = v_gmax dt``;
``r = p_g - p_a1``, ``s = p_a2 - p_a1 = v_a1 dt``.

Evader (thesis 3.16-3.23): ``p_g1 = p_g + v_g dt``,
``p_g2 = p_g1 + (v_g + a dt) dt``; the UAV reaches ``p_a1 = p_a + c_a e``,
``c_a = v_amax dt``; ``q = p_g1 - p_a``, ``w = p_g2 - p_g1``.
"""
from __future__ import annotations

from typing import Any


def dot(a: Any, b: Any) -> Any:
    """Inner product over axis 0 (works for CasADi columns and broadcast numpy arrays)."""
    return sum(a[i] * b[i] for i in range(a.shape[0]))


def smooth_norm(a: Any, eps: float, xp: Any) -> Any:
    """``sqrt(|a|^2 + eps^2)``: the Euclidean norm, differentiable at ``a = 0`` (error <= eps)."""
    return xp.sqrt(dot(a, a) + eps**2)


# ---------------------------------------------------------------------- tracker
def tracker_geometry(p_a: Any, v_a: Any, p_g: Any, u: Any, dt: float) -> tuple[Any, Any]:
    """``r = p_g - p_a1`` and ``s = p_a2 - p_a1`` of the Euler prediction (3.5)-(3.6), m."""
    r = p_g - (p_a + v_a * dt)
    s = (v_a + u * dt) * dt
    return r, s


def tracker_kim(r: Any, s: Any, c: Any, e: Any) -> Any:
    """``J(u, e) = |p_g1 - p_a1|^2 + |p_g1 - p_a2|^2`` (3.13)-(3.14), m^2 (``target_model="kim"``)."""
    a = r + c * e
    b = r - s + c * e
    return dot(a, a) + dot(b, b)


def tracker_kim_base(r: Any, s: Any, c: Any) -> Any:
    """The part of the closed-form worst case without the norm: ``|r|^2 + |r - s|^2 + 2 c^2``, m^2."""
    d = r - s
    return dot(r, r) + dot(d, d) + 2 * c**2


def tracker_kim_worst(r: Any, s: Any, c: Any, eps: float, xp: Any) -> Any:
    """Closed-form ``max_e J = |r|^2 + |r - s|^2 + 2 c^2 + 2 c |2r - s|`` (``target_model="kim"``), m^2.

    ``J`` is affine in ``e`` apart from the constant ``2 c^2``: its cross term
    ``2 c e . (2r - s)`` is largest at ``e = (2r - s)/|2r - s|``. The norm is
    smoothed by ``eps`` (m), an over-estimate of at most ``2 c eps``.
    """
    return tracker_kim_base(r, s, c) + 2 * c * smooth_norm(2 * r - s, eps, xp)


def tracker_kim_direction(r: Any, s: Any, eps: float, xp: Any) -> Any:
    """The worst target direction ``e = (2r - s)/|2r - s|`` of the closed form."""
    a = 2 * r - s
    return a / smooth_norm(a, eps, xp)


def tracker_flee(r: Any, s: Any, c: Any, e: Any, eps: float, xp: Any) -> Any:
    """``J = |p_g1 - p_a1|^2 + (|p_g1 - p_a2| + c)^2``: (3.14)-(3.15), m^2 (``target_model="flee"``).

    The thesis' wording: after reaching ``p_g1`` the target flees straight away
    from ``p_a2`` at full speed. No closed form for the maximum over ``e``.
    """
    a = r + c * e
    b = r - s + c * e
    return dot(a, a) + (smooth_norm(b, eps, xp) + c) ** 2


# ---------------------------------------------------------------------- evader
def evader_geometry(p_a: Any, p_g: Any, v_g: Any, a: Any, dt: float) -> tuple[Any, Any]:
    """``q = p_g1 - p_a`` and ``w = p_g2 - p_g1`` of the target's Euler prediction, m."""
    q = p_g + v_g * dt - p_a
    w = (v_g + a * dt) * dt
    return q, w


def evader_kim(q: Any, w: Any, c_a: Any, e: Any) -> Any:
    """``J_g(a, e) = |p_g1 - p_a1|^2 + |p_g2 - p_a1|^2`` (3.20)-(3.23), m^2."""
    x = q - c_a * e
    y = q + w - c_a * e
    return dot(x, x) + dot(y, y)


def evader_kim_base(q: Any, w: Any, c_a: Any) -> Any:
    """The part of the closed-form best response without the norm: ``|q|^2 + |q + w|^2 + 2 c_a^2``, m^2."""
    y = q + w
    return dot(q, q) + dot(y, y) + 2 * c_a**2


def evader_kim_best(q: Any, w: Any, c_a: Any, eps: float, xp: Any) -> Any:
    """Closed-form ``min_e J_g = |q|^2 + |q + w|^2 + 2 c_a^2 - 2 c_a |2q + w|`` (3.19), m^2.

    The smoothed norm under-estimates the minimum by at most ``2 c_a eps``.
    """
    return evader_kim_base(q, w, c_a) - 2 * c_a * smooth_norm(2 * q + w, eps, xp)


def evader_kim_direction(q: Any, w: Any, eps: float, xp: Any) -> Any:
    """The UAV's best-response direction ``e = (2q + w)/|2q + w|``."""
    a = 2 * q + w
    return a / smooth_norm(a, eps, xp)


def evader_flee(q: Any, w: Any, c_a: Any, e: Any, eps: float, xp: Any) -> Any:
    """Mirror of :func:`tracker_flee`: ``|p_g1 - p_a1|^2 + max(0, |p_g2 - p_a1| - c_a)^2``, m^2.

    After reaching ``p_a1`` the UAV closes straight in on ``p_g2`` at full
    speed (thesis 3.21-3.22); once it can reach the target the distance is zero.
    """
    x = q - c_a * e
    y = q + w - c_a * e
    return dot(x, x) + xp.fmax(smooth_norm(y, eps, xp) - c_a, 0) ** 2
