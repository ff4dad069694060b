"""The instantaneous moving frame of the 2D-to-3D extension, thesis (3.24)-(3.26), Algorithm 2.

``x_m = v_g/|v_g|``, ``z_m = (v_a x v_g)/|v_a x v_g|``, ``y_m = z_m x x_m``,
``D_Rm = [x_m y_m z_m]`` maps moving-frame vectors to the world, ``u = D_Rm u_m``.

Two choices beyond the thesis:

- ``z_m`` is flipped to point upward (``z_m . e_z >= 0``). (3.24)'s sign
  depends on the order of the two velocities; with the flip, a planar
  engagement gives ``z_m = e_z`` and the moving-frame problem is the planar
  problem rotated about the vertical, so asymmetric body-frame limits keep
  their meaning (left stays left).
- (3.24) divides by zero when the velocities are parallel or ``v_g = 0``.
  Then the frame falls back to the horizontal plane: ``z_m = e_z``, ``x_m``
  along the horizontal part of ``v_g`` (else of ``v_a``, else ``e_x``).
  The same fallback is taken when the moving plane would tilt more than
  ``MAX_TILT`` from the horizontal: that happens when the two planar headings
  nearly coincide while the climb rates differ, where ``z_m`` is almost
  horizontal and the upward flip would reverse its horizontal part from one
  update to the next (a lateral command chattering at +-2.6 m/s^2 was seen in
  ``ch3-evasive-3d``); a fixed wing does not track in a near-vertical plane.
"""
from __future__ import annotations

import numpy as np

# Relative size of |v_a x v_g| (to |v_a||v_g|) and of |v_g| (m/s) below which (3.24) is ill-conditioned.
PARALLEL_TOL = 1e-6
# Largest tilt (rad) of the moving plane from the horizontal before the horizontal fallback is used.
MAX_TILT = np.pi / 3


def moving_frame(v_a: np.ndarray, v_g: np.ndarray) -> tuple[np.ndarray, bool]:
    """``D_Rm`` (3x3, columns ``x_m, y_m, z_m`` in world coordinates) and whether it fell back.

    Parameters
    ----------
    v_a, v_g : numpy.ndarray
        UAV and target velocities (3,), m/s.

    Returns
    -------
    (numpy.ndarray, bool)
        The rotation and ``True`` when the horizontal-plane fallback was used.
    """
    v_a, v_g = np.asarray(v_a, dtype=float), np.asarray(v_g, dtype=float)
    speed_g = np.linalg.norm(v_g)
    cross = np.cross(v_a, v_g)
    if speed_g > PARALLEL_TOL and np.linalg.norm(cross) > PARALLEL_TOL * np.linalg.norm(v_a) * speed_g:
        x_m = v_g / speed_g
        z_m = cross / np.linalg.norm(cross)
        if z_m[2] < 0:
            z_m = -z_m
        if z_m[2] >= np.cos(MAX_TILT):
            return np.column_stack([x_m, np.cross(z_m, x_m), z_m]), False
    x_m = np.array([1.0, 0.0, 0.0])
    for v in (v_g, v_a):
        horizontal = np.array([v[0], v[1], 0.0])
        if np.linalg.norm(horizontal) > PARALLEL_TOL:
            x_m = horizontal / np.linalg.norm(horizontal)
            break
    z_m = np.array([0.0, 0.0, 1.0])
    return np.column_stack([x_m, np.cross(z_m, x_m), z_m]), True
