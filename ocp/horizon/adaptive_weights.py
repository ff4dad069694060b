"""Adaptive tracking weights of section 7.3.1 (the ``Q_p, R_u, Q_f`` of eq. 7.8).

The thesis states only that the weighting matrices "are updated based on the
tracking error"; it prints no law. Ours is a bounded, continuous, monotone
schedule on the current position error ``e`` (7.9):

``s = e / (e + e_ref)`` in ``[0, 1)``,
``Q_p = w_pos (1 + gain s)``, ``Q_f = w_final (1 + gain s)``, ``R_u = w_u / (1 + gain s)``.

Far from the target (``e >> e_ref``) position errors weigh up to ``1 + gain``
times more and control effort as much less, so the UAV closes in harder; near
it (``e << e_ref``) the base weights return and the approach is smooth.
"""
from __future__ import annotations

from chase.models._validate import nonnegative, positive
from chase.ocp.horizon.tracking import TrackingWeights


def adapt_weights(error: float, base: TrackingWeights, *, e_ref: float = 20.0,
                  gain: float = 1.0) -> TrackingWeights:
    """Weights for the current tracking error.

    Parameters
    ----------
    error : float
        Current UAV-target distance ``e_p`` of eq. (7.9), m (>= 0).
    base : TrackingWeights
        Weights at zero error.
    e_ref : float
        Error at which half the adaptation is applied, m (> 0).
    gain : float
        Largest relative change of each weight (>= 0; 0 disables adaptation).

    Returns
    -------
    TrackingWeights
    """
    e = nonnegative("error", error)
    s = e / (e + positive("e_ref", e_ref))
    scale = 1.0 + nonnegative("gain", gain) * s
    return TrackingWeights(base.w_pos * scale, base.w_u / scale, base.w_final * scale)
