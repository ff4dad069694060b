"""Net-carrying guided projectile: 3D true proportional navigation with retardation.

Thesis section 7.5 and 7.6.3. The printed guidance equations (7.17) and
(7.19) are garbled (``docs/deviations.md``, "Projectile and wind"), so the
guidance is standard 3D true proportional navigation (TPN). With the
projectile state ``x_p = [p_p, v_p]`` and the target state ``x_q = [p_q, v_q]``
(East-North-Up, m and m/s):

- line of sight ``r = p_q - p_p`` and relative velocity ``v_rel = v_q - v_p``;
- LOS rate ``Omega = (r x v_rel) / |r|^2`` (rad/s);
- closing speed ``V_c = -(r . v_rel) / |r|`` (m/s);
- TPN command ``a_PN = N_p V_c (Omega x r / |r|)``, perpendicular to the LOS,
  which equals ``N_p V_c v_rel_perp / |r|``;
- the retardation of (7.18), read as an axial deceleration against the
  projectile's velocity once inside ``d_slow``:
  ``a_ret = -k_pr max(0, d_slow - |r|) v_p / |v_p|``;
- the total ``a_PN + a_ret`` saturated to the norm ``u_pmax`` (direction kept).

The projectile is a 3D point mass ``p' = v, v' = a`` whose speed is limited to
``v_pmax``: :func:`projectile_step` integrates one RK4 step with the acceleration
held constant and then scales the velocity back onto the sphere ``|v| = v_pmax``
if it left it. Scaling after the step (instead of a drag term) keeps the
continuous dynamics a plain double integrator, which is what an OCP wants, and
makes the limit exact at every sample; the position of that step used the
unclipped velocity, an error below ``u_pmax dt^2 / 2``.

Retardation tuning (defaults ``k_pr = 1.5 1/s^2``, ``d_slow = 12 m``): inside
``d_slow`` the deceleration grows linearly to ``k_pr (d_slow - 2 m) = 15 m/s^2``
(saturated at ``u_pmax``) at the 2 m deployment radius. Along the LOS,
``V_c dV_c/d|r| = k_pr (d_slow - |r|)``, so the closing speed at deployment is
about ``sqrt(V_c0^2 - K)`` with ``K = k_pr (d_slow - 2)^2 = 150 m^2/s^2`` (133 once
the saturation is counted). The law
does not look at ``V_c``, so ``K`` must stay below the smallest ``V_c0^2`` it must
still catch: a 7 m/s target fled from behind at 20 m/s gives ``V_c0^2 = 169``.
Within that bound the projectile meets a hovering target at about 16.5 m/s
instead of 20 m/s and a 7 m/s fleeing one at a closing speed of about 6 m/s
instead of 13 m/s; no choice of ``k_pr, d_slow`` brings a hovering target's
arrival below ``sqrt(20^2 - 169) ~ 15 m/s`` without losing 7 m/s tail chases.
``tests/models/test_projectile.py`` checks both sides.
"""
from __future__ import annotations

import functools
from collections.abc import Callable
from dataclasses import dataclass

import casadi as ca
import numpy as np

from chase.models._validate import positive, vector
from chase.models.discretise import rk4
from chase.models.params import ProjectileParams

# Squared-length guards (m^2, m^2/s^2): keep |r| -> 0 and |v_p| -> 0 finite and
# differentiable; far below any length that matters at a 2 m capture radius.
_EPS_R2 = 1e-6
_EPS_V2 = 1e-6


def _saturate(a: ca.SX, limit: float) -> ca.SX:
    """Scale ``a`` onto the ball ``|a| <= limit``; no square root of zero, so AD-safe."""
    return a * ca.sqrt(limit**2 / ca.fmax(ca.dot(a, a), limit**2))


def _geometry(x_p: ca.SX, x_t: ca.SX) -> tuple[ca.SX, ca.SX, ca.SX, ca.SX]:
    """Guarded ``r, |r|, Omega, V_c`` of the engagement."""
    r = x_t[:3] - x_p[:3]
    v_rel = x_t[3:] - x_p[3:]
    r2 = ca.dot(r, r) + _EPS_R2
    r_norm = ca.sqrt(r2)
    return r, r_norm, ca.cross(r, v_rel) / r2, -ca.dot(r, v_rel) / r_norm


def engagement_geometry() -> ca.Function:
    """Range ``|r|`` (m), LOS rate ``Omega`` (rad/s) and closing speed ``V_c`` (m/s).

    Returns
    -------
    casadi.Function
        ``engagement_geometry(x_p[6], x_target[6]) -> (range, los_rate[3], closing_speed)``.
    """
    x_p, x_t = ca.SX.sym("x_p", 6), ca.SX.sym("x_target", 6)
    _, r_norm, omega, v_c = _geometry(x_p, x_t)
    return ca.Function("engagement_geometry", [x_p, x_t], [r_norm, omega, v_c],
                       ["x_p", "x_target"], ["range", "los_rate", "closing_speed"])


def pn_guidance(params: ProjectileParams) -> ca.Function:
    """True proportional navigation with the retardation of thesis eq. (7.18).

    ``a = sat_{u_pmax}(N_p V_c (Omega x r/|r|) - k_pr max(0, d_slow - |r|) v_p/|v_p|)``
    in m/s^2, with ``Omega`` and ``V_c`` as in the module docstring.

    Parameters
    ----------
    params : ProjectileParams
        Gains and limits; ``k_pr = 0`` gives pure TPN.

    Returns
    -------
    casadi.Function
        ``pn_guidance(x_p[6], x_target[6]) -> a[3]``.
    """
    x_p, x_t = ca.SX.sym("x_p", 6), ca.SX.sym("x_target", 6)
    r, r_norm, omega, v_c = _geometry(x_p, x_t)
    a_pn = params.N_p * v_c * ca.cross(omega, r / r_norm)
    v_p = x_p[3:]
    heading = v_p / ca.sqrt(ca.dot(v_p, v_p) + _EPS_V2)
    a_ret = -params.k_pr * ca.fmax(0.0, params.d_slow - r_norm) * heading
    return ca.Function("pn_guidance", [x_p, x_t], [_saturate(a_pn + a_ret, params.u_pmax)],
                       ["x_p", "x_target"], ["a"])


def projectile_dynamics() -> ca.Function:
    """Point-mass dynamics ``xdot = [v, a]`` (m/s, m/s^2).

    Returns
    -------
    casadi.Function
        ``projectile(x[6], a[3]) -> xdot[6]``; the limits live in the guidance
        (``u_pmax``) and in :func:`projectile_step` (``v_pmax``).
    """
    x, a = ca.SX.sym("x", 6), ca.SX.sym("a", 3)
    return ca.Function("projectile", [x, a], [ca.vertcat(x[3:], a)], ["x", "u"], ["xdot"])


def projectile_step(params: ProjectileParams, n_sub: int = 4) -> ca.Function:
    """One RK4 step of :func:`projectile_dynamics`, then the speed limit ``v_pmax``.

    ``v+ <- v+ min(1, v_pmax / |v+|)``, written without a square root of zero.

    Returns
    -------
    casadi.Function
        ``projectile_step(x[6], u[3], dt) -> x_next[6]``.
    """
    f = rk4(projectile_dynamics(), n_sub=n_sub)
    x, a, dt = ca.SX.sym("x", 6), ca.SX.sym("u", 3), ca.SX.sym("dt")
    x_next = f(x, a, dt)
    return ca.Function("projectile_step", [x, a, dt],
                       [ca.vertcat(x_next[:3], _saturate(x_next[3:], params.v_pmax))],
                       ["x", "u", "dt"], ["x_next"])


def launch(uav_pos: np.ndarray, uav_vel: np.ndarray, target_pos: np.ndarray,
           params: ProjectileParams, target_vel: np.ndarray | None = None) -> np.ndarray:
    """Initial projectile state from the UAV's state (thesis 7.6.3).

    The projectile leaves from the UAV's position with the UAV's velocity plus a
    muzzle velocity ``m`` of at most ``v_launch`` relative to the UAV, aimed so that
    the resulting velocity comes as close as it can to the desired one:
    ``m = sat_{v_launch}(v_des - v_a)``, ``v_0 = sat_{v_pmax}(v_a + m)``.
    ``v_des`` flies at ``v_pmax`` on the collision course against a target moving
    at constant ``target_vel`` (its component across the LOS matched, so the LOS
    does not rotate), or straight along the LOS when ``target_vel`` is not given
    or too fast to match.

    Parameters
    ----------
    uav_pos, uav_vel : array_like
        UAV position (m) and ground velocity (m/s), 3 entries each.
    target_pos : array_like
        Target position (m).
    params : ProjectileParams
    target_vel : array_like, optional
        Target velocity (m/s) for the lead angle.

    Returns
    -------
    numpy.ndarray
        ``[p(3), v(3)]`` in m and m/s.
    """
    p_a = vector("uav_pos", uav_pos, 3)
    v_a = vector("uav_vel", uav_vel, 3)
    los = vector("target_pos", target_pos, 3) - p_a
    distance = float(np.linalg.norm(los))
    if distance == 0.0:
        raise ValueError("target_pos: must differ from uav_pos (the LOS is undefined)")
    e_los = los / distance
    v_des = params.v_pmax * e_los
    if target_vel is not None:
        v_q = vector("target_vel", target_vel, 3)
        across = v_q - (v_q @ e_los) * e_los
        along2 = params.v_pmax**2 - across @ across
        if along2 > 0.0:
            v_des = across + np.sqrt(along2) * e_los
    return np.concatenate([p_a, _clip_norm(v_a + _clip_norm(v_des - v_a, params.v_launch), params.v_pmax)])


def _clip_norm(v: np.ndarray, limit: float) -> np.ndarray:
    norm = float(np.linalg.norm(v))
    return v * (limit / norm) if norm > limit else v


@dataclass(frozen=True, eq=False)
class EngagementResult:
    """Outcome of one projectile engagement from :func:`simulate_engagement`.

    Attributes
    ----------
    success : bool
        The range came within ``capture_radius`` (the net deploys).
    miss_distance : float
        Minimum range reached (m), taken on the straight segments between samples.
    time_to_intercept : float or None
        First time (s) the range reached ``capture_radius``; ``None`` on a miss.
    closing_speed : float
        ``V_c`` (m/s) at interception, or at the last sample on a miss
        (negative when the range was opening).
    t : numpy.ndarray
        Sample times ``(K,)`` in s.
    x_p, x_target : numpy.ndarray
        Projectile and target states ``(K, 6)``.
    a : numpy.ndarray
        Commanded acceleration ``(K - 1, 3)`` held over ``[t_k, t_k+1)``.
    """

    success: bool
    miss_distance: float
    time_to_intercept: float | None
    closing_speed: float
    t: np.ndarray
    x_p: np.ndarray
    x_target: np.ndarray
    a: np.ndarray


TargetMotion = Callable[[float], np.ndarray] | np.ndarray


@functools.lru_cache(maxsize=16)
def _closed_loop(params: ProjectileParams, n_sub: int) -> tuple[ca.Function, ca.Function]:
    """Guidance and step fused into one Function, built once per parameter set."""
    x_p, x_t, dt = ca.SX.sym("x_p", 6), ca.SX.sym("x_target", 6), ca.SX.sym("dt")
    a = pn_guidance(params)(x_p, x_t)
    step = ca.Function("pn_closed_loop", [x_p, x_t, dt], [projectile_step(params, n_sub)(x_p, a, dt), a])
    return step, engagement_geometry()


def _first_entry(r0: np.ndarray, r1: np.ndarray, radius: float) -> tuple[float, float | None]:
    """Minimum of ``|r0 + s (r1 - r0)|`` over ``s in [0, 1]`` and the first ``s`` inside ``radius``."""
    d = r1 - r0
    dd = float(d @ d)
    s_min = 0.0 if dd == 0.0 else float(np.clip(-(r0 @ d) / dd, 0.0, 1.0))
    closest = float(np.linalg.norm(r0 + s_min * d))
    if closest > radius:
        return closest, None
    c = float(r0 @ r0) - radius**2
    if c <= 0.0:
        return closest, 0.0
    b = float(r0 @ d)
    return closest, (-b - np.sqrt(max(b * b - dd * c, 0.0))) / dd


def _target_sampler(target: TargetMotion, dt: float, n_steps: int) -> tuple[Callable[[int], np.ndarray], int]:
    """Target state by step index, and the number of steps the target motion covers."""
    if callable(target):
        return lambda k: vector("target state", target(k * dt), 6), n_steps
    traj = np.asarray(target, dtype=float)
    if traj.ndim != 2 or traj.shape[1] != 6 or traj.shape[0] < 2:
        raise ValueError(f"target: must be a callable of time or an array (K >= 2, 6), got shape {traj.shape}")
    return lambda k: traj[k], min(n_steps, traj.shape[0] - 1)


def simulate_engagement(x_p0: np.ndarray, target: TargetMotion, params: ProjectileParams,
                        dt: float = 0.04, t_max: float = 20.0, *, open_time: float = 1.0,
                        n_sub: int = 2) -> EngagementResult:
    """Fly the projectile under :func:`pn_guidance` until capture, a lasting miss or ``t_max``.

    The guidance is sampled every ``dt`` with the target state at that instant and
    held over the step (a digital autopilot). Between samples the relative motion
    is treated as a straight segment to find the closest approach and the entry
    into the capture sphere.

    Parameters
    ----------
    x_p0 : array_like
        Initial projectile state ``[p, v]`` (m, m/s), e.g. from :func:`launch`.
    target : callable or numpy.ndarray
        The target's motion, owned by the caller: either ``target(t) -> [p, v]``
        (t in s) or an array ``(K, 6)`` whose row ``k`` is the state at ``k dt``
        (the run then ends at the array's last row at the latest).
    params : ProjectileParams
    dt : float
        Guidance and integration step (s).
    t_max : float
        Time limit (s).
    open_time : float
        The range is taken to be opening for good, and the run ends as a miss,
        once it has grown at every step for this long (s).
    n_sub : int
        RK4 sub-steps per ``dt``.

    Returns
    -------
    EngagementResult
    """
    dt = positive("dt", dt)
    t_max = positive("t_max", t_max)
    open_time = positive("open_time", open_time)
    step, geometry = _closed_loop(params, n_sub)
    sample, n_steps = _target_sampler(target, dt, int(np.ceil(t_max / dt - 1e-9)))

    x_p = np.zeros((n_steps + 1, 6))
    x_t = np.zeros((n_steps + 1, 6))
    acc = np.zeros((n_steps, 3))
    x_p[0] = vector("x_p0", x_p0, 6)
    x_t[0] = sample(0)
    miss = float(np.linalg.norm(x_t[0, :3] - x_p[0, :3]))
    opening_steps, s_hit, k_end = 0, None, n_steps
    for k in range(n_steps):
        x_next, a = step(x_p[k], x_t[k], dt)
        x_p[k + 1] = np.asarray(x_next).ravel()
        acc[k] = np.asarray(a).ravel()
        x_t[k + 1] = sample(k + 1)
        r0, r1 = x_t[k, :3] - x_p[k, :3], x_t[k + 1, :3] - x_p[k + 1, :3]
        closest, s_hit = _first_entry(r0, r1, params.capture_radius)
        miss = min(miss, closest)
        if s_hit is not None:
            k_end = k + 1
            break
        opening_steps = opening_steps + 1 if r1 @ r1 > r0 @ r0 else 0
        if opening_steps * dt >= open_time:
            k_end = k + 1
            break

    if s_hit is None:
        t_hit, end_p, end_t = None, x_p[k_end], x_t[k_end]
    else:
        t_hit = (k_end - 1 + s_hit) * dt
        end_p = (1 - s_hit) * x_p[k_end - 1] + s_hit * x_p[k_end]
        end_t = (1 - s_hit) * x_t[k_end - 1] + s_hit * x_t[k_end]
    closing = float(geometry(end_p, end_t)[2])
    arrays = [np.array(v) for v in (np.arange(k_end + 1) * dt, x_p[:k_end + 1], x_t[:k_end + 1], acc[:k_end])]
    for arr in arrays:
        arr.setflags(write=False)
    return EngagementResult(t_hit is not None, miss, t_hit, closing, *arrays)
