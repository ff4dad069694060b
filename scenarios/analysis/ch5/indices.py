"""The thesis' own performance indices of chapter 5: energy (5.30)-(5.34), score (5.35), wind score (5.36).

Pure numpy functions of one UAV's and one target's logged tracks (``(T, 3)``
or ``(T, 2)`` arrays, m and m/s, sample ``k`` at time ``t_k``). The printed
equations are garbled in places; each function's docstring gives the
equations as we read them and why. ``d_k = |x_q,k - x_a,k|`` is the
UAV-target distance (m) throughout.

How (5.30)-(5.35) are read (``docs/deviations.md``, "Energy" and "Score"):

- energy: an energy-to-go estimated at every sample from the current range
  ``d_rem = d_k`` and summed over the run (5.34b); each phase's *distance* is
  priced at ``u_max`` (work per unit mass, J/kg) so that the four terms share
  a unit, where (5.30) prints a distance (m), (5.31b) a distance times a time
  (m s) and (5.33c) ``r_tgt^2 u_max / 2`` (m^3/s^2); the cruise distance
  ``d_drd`` is clamped at zero as (5.33b) clamps ``t_vmx``. The per-sample
  mean is reported beside the sum, which grows with the sample rate;
- score: per step, the range's relative change times the speed utilisation
  ``|v_a| / v_max``, averaged over the steps (the printed sum of (5.35) grows
  with the run's length, and Table 5.1's 0.78-0.92 are fractions), with the
  sign of the range term turned so that closing scores (the printed
  ``d_cur / d_prv`` rewards opening the range);
- wind score: the mean of (5.36) over a window.

What they measure (``docs/deviations.md``, "Table 5.1, measured"). With
chapter 5's airframe (``v_max = 10 m/s``, ``u_max = 5 m/s^2``) and
``r_tgt = 10 m``, every sample costs ``e_k = 100 + 50 + 5 max(d_k - 20, 0)``
J/kg: the energy index is an affine function of the range beyond
``d_dec + r_tgt = 20 m`` and does not depend on the UAV's speed, path or
control; a UAV within 20 m of the target scores the floor of 150 J/kg. The
score's range term moves by ``|d_dot| dt / d``, about 0.4 % per 0.1 s step at
10 m/s and 25 m, and only an opening step loses it: over the ``ch5-adaptive``
runs it averaged 0.990-0.996, so the score is the UAV's mean speed ratio
``mean |v_a| / v_max`` to within 1 %, whatever the controller does to the
range.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from chase.models import _validate as val

SCORE_VARIANTS = ("text", "printed")
_EPS = 1e-9  # m or m/s: a distance or speed below this is zero


def _tracks(**arrays: np.ndarray) -> list[np.ndarray]:
    """Validate same-length ``(T, 2|3)`` finite tracks (T >= 1); one-line errors naming the array."""
    out, length = [], None
    for name, value in arrays.items():
        a = np.asarray(value, dtype=float)
        if a.ndim != 2 or a.shape[1] not in (2, 3) or a.shape[0] < 1:
            raise ValueError(f"{name}: must have shape (T, 2) or (T, 3), got {a.shape}")
        if not np.all(np.isfinite(a)):
            raise ValueError(f"{name}: must be finite")
        if length is not None and a.shape[0] != length:
            raise ValueError(f"{name}: must have {length} samples like the others, got {a.shape[0]}")
        length = a.shape[0]
        out.append(a)
    return out


def relative_distance(uav_pos: np.ndarray, target_pos: np.ndarray) -> np.ndarray:
    """``d_k = |x_q,k - x_a,k|`` (m), shape ``(T,)``."""
    x_a, x_q = _tracks(uav_pos=uav_pos, target_pos=target_pos)
    return np.linalg.norm(x_q - x_a, axis=1)


@dataclass(frozen=True)
class EnergyBreakdown:
    """Per-sample terms of the thesis' energy index (see :func:`thesis_energy`).

    Attributes
    ----------
    e_vmax, e_dec, e_trv, e_tgt : numpy.ndarray
        The four phases of (5.30)-(5.33) at each sample, J/kg (m^2/s^2).
    e_step : numpy.ndarray
        Their sum, the summand of (5.34b), J/kg.
    t_tot : numpy.ndarray
        Total time of travel (5.34a) at each sample, s.
    """

    e_vmax: np.ndarray
    e_dec: np.ndarray
    e_trv: np.ndarray
    e_tgt: np.ndarray
    e_step: np.ndarray
    t_tot: np.ndarray

    @property
    def total(self) -> float:
        """``E_tot = sum_k e_step,k`` (5.34b), J/kg (a per-sample sum: it grows with the sample rate)."""
        return float(np.sum(self.e_step))

    @property
    def mean(self) -> float:
        """``E_tot / T``, J/kg: the per-sample mean, comparable across sample rates."""
        return float(np.mean(self.e_step))


def thesis_energy(uav_pos: np.ndarray, uav_vel: np.ndarray, target_pos: np.ndarray, *, v_max: float,
                  u_max: float, r_tgt: float = 10.0) -> EnergyBreakdown:
    """The energy index of thesis 5.7.1, (5.30)-(5.34), per unit mass.

    At every sample the thesis estimates the energy needed to reach the target
    from the current distance ``d_rem = d_k`` with a bang-coast-bang profile
    (accelerate to ``v_max``, cruise, decelerate, manoeuvre inside the target
    radius ``r_tgt``), and sums the estimates over the run (5.34b). With
    ``t_stp = v_max / u_max`` (5.31a), ``d_dec = u_max t_stp^2 / 2`` (5.32a) and
    the cruise distance ``d_drd = max(0, d_rem - d_dec - r_tgt)`` (5.32b)::

        e_vmax = u_max (v_max^2 / (2 u_max)) = v_max^2 / 2      (5.30)
        e_dec  = u_max d_dec                 = v_max^2 / 2      (5.31b)
        e_trv  = u_max d_drd                                    (5.32c)
        e_tgt  = u_max r_tgt                                    (5.33c)
        t_tot  = t_stp + d_rem / |v_a| + d_drd / v_max          (5.33a-b), (5.34a)

    Reading: the text says the energy is proportional to the distance
    travelled, and (5.32c) prices a distance at ``u_max`` (work per unit mass
    of the thrust ``u_max`` over it). (5.30) prints the acceleration distance
    ``v_max^2 / (2 u_max)``, (5.31b) that distance times ``t_stp`` (m s) and
    (5.33c) ``r_tgt^2 u_max / 2`` (m^3/s^2): we price each phase's distance at
    ``u_max`` alike so that the four terms share the unit J/kg and can be
    added. ``d_drd`` is clamped at zero, as (5.33b) does for ``t_vmx``.

    Parameters
    ----------
    uav_pos, uav_vel, target_pos : numpy.ndarray
        ``(T, 3)`` (or ``(T, 2)``) tracks, m and m/s.
    v_max : float
        The UAV's top speed ``v_a_max``, m/s.
    u_max : float
        Its acceleration limit ``u_a_max``, m/s^2.
    r_tgt : float
        Target radius of the close manoeuvre, m (the thesis gives none; 10 m is
        chapter 6's closest allowed approach to a target, ``d_min`` of 6.6.1).
    """
    x_a, v_a, x_q = _tracks(uav_pos=uav_pos, uav_vel=uav_vel, target_pos=target_pos)
    v_max, u_max = val.positive("v_max", v_max), val.positive("u_max", u_max)
    r_tgt = val.nonnegative("r_tgt", r_tgt)
    d_rem = np.linalg.norm(x_q - x_a, axis=1)
    t_stp = v_max / u_max
    d_dec = 0.5 * u_max * t_stp**2
    d_drd = np.maximum(d_rem - d_dec - r_tgt, 0.0)
    half_v2 = np.full_like(d_rem, 0.5 * v_max**2)
    e_trv, e_tgt = u_max * d_drd, np.full_like(d_rem, u_max * r_tgt)
    speed = np.maximum(np.linalg.norm(v_a, axis=1), _EPS)
    return EnergyBreakdown(e_vmax=half_v2, e_dec=half_v2.copy(), e_trv=e_trv, e_tgt=e_tgt,
                           e_step=2.0 * half_v2 + e_trv + e_tgt, t_tot=t_stp + d_rem / speed + d_drd / v_max)


def thesis_score_steps(uav_pos: np.ndarray, uav_vel: np.ndarray, target_pos: np.ndarray, *, v_max: float,
                       variant: str = "text") -> np.ndarray:
    """Per-step terms ``s_k`` (k = 1..T-1) of the performance score (5.35), each in ``[0, 1]``.

    (5.35) prints ``sum_t (1 - (d_prv - d_cur)/d_prv) |v_a| / v_max``. Its
    first factor is ``d_cur / d_prv``: above 1 when the range *opens*, which
    contradicts the text ("a higher score implies the UAV was more effective
    in ... closing the distance") and is not bounded. We read::

        s_k = clip(1 - (d_k - d_k-1) / d_k-1, 0, 1) * clip(|v_a,k| / v_max, 0, 1)

    (``variant="text"``): holding or closing the range scores the speed
    utilisation ``|v_a| / v_max``, opening it loses its relative rate.
    ``variant="printed"`` keeps the printed factor ``clip(d_k / d_k-1, 0, 1)``.
    ``d_prv`` is the distance at the previous sample (the text's "distance
    covered in the previous time step" is a slip). A step from ``d_k-1 = 0``
    scores 1 if the range stays zero, else 0.
    """
    if variant not in SCORE_VARIANTS:
        raise ValueError(f"variant: must be one of {SCORE_VARIANTS}, got {variant!r}")
    x_a, v_a, x_q = _tracks(uav_pos=uav_pos, uav_vel=uav_vel, target_pos=target_pos)
    v_max = val.positive("v_max", v_max)
    if x_a.shape[0] < 2:
        raise ValueError(f"uav_pos: the score needs at least 2 samples, got {x_a.shape[0]}")
    d = np.linalg.norm(x_q - x_a, axis=1)
    prv, cur = d[:-1], d[1:]
    safe = np.where(prv > _EPS, prv, 1.0)
    ratio = cur / safe if variant == "printed" else 2.0 - cur / safe
    closing = np.where(prv > _EPS, np.clip(ratio, 0.0, 1.0), (cur <= _EPS).astype(float))
    return closing * np.clip(np.linalg.norm(v_a[1:], axis=1) / v_max, 0.0, 1.0)


def thesis_score(uav_pos: np.ndarray, uav_vel: np.ndarray, target_pos: np.ndarray, *, v_max: float,
                 variant: str = "text") -> float:
    """The performance score (5.35) averaged per step, in ``[0, 1]``: ``mean_k s_k``.

    See :func:`thesis_score_steps` for ``s_k`` and the reading of (5.35)
    (``docs/deviations.md``, "Score (5.35)").
    """
    return float(np.mean(thesis_score_steps(uav_pos, uav_vel, target_pos, v_max=v_max, variant=variant)))


def wind_score(t: np.ndarray, uav_pos: np.ndarray, uav_vel: np.ndarray, target_pos: np.ndarray,
               window: tuple[float, float] | None = None) -> float:
    """The wind-disturbance score (5.36), ``d_k / |v_a,k|`` (s), averaged over a time window.

    (5.36) defines the ratio of the relative distance to the UAV's speed, a
    time to close the range, but not how it is aggregated over the run; we
    take its mean over the samples with ``t0 <= t_k <= t1``: pass the gust's
    window, extended by the recovery time of interest, or ``None`` for the
    whole run. Lower is better. Speeds below 1e-9 m/s count as 1e-9.

    Parameters
    ----------
    t : numpy.ndarray
        ``(T,)`` sample times, s.
    uav_pos, uav_vel, target_pos : numpy.ndarray
        ``(T, 3)`` tracks.
    window : (float, float), optional
        ``(t0, t1)``, s.
    """
    x_a, v_a, x_q = _tracks(uav_pos=uav_pos, uav_vel=uav_vel, target_pos=target_pos)
    t = np.asarray(t, dtype=float)
    if t.shape != (x_a.shape[0],) or not np.all(np.isfinite(t)):
        raise ValueError(f"t: must be {x_a.shape[0]} finite sample times, got shape {t.shape}")
    mask = np.ones(t.shape, dtype=bool)
    if window is not None:
        t0, t1 = val.interval("window", window)
        mask = (t >= t0) & (t <= t1)
        if not mask.any():
            raise ValueError(f"window: [{t0:g}, {t1:g}] s contains no sample")
    ratio = np.linalg.norm(x_q - x_a, axis=1) / np.maximum(np.linalg.norm(v_a, axis=1), _EPS)
    return float(np.mean(ratio[mask]))


__all__ = [
    "SCORE_VARIANTS",
    "EnergyBreakdown",
    "relative_distance",
    "thesis_energy",
    "thesis_score",
    "thesis_score_steps",
    "wind_score",
]
