"""The table of the rigid-body quadrotor target plant (``[target]`` with ``model = "quadrotor"``).

Validated apart from the plant, whose model is CasADi, so that a scenario file is checked without it;
:mod:`chase.scenarios.sim.quadrotor_plant` re-exports it.
"""
from __future__ import annotations

from dataclasses import dataclass

from chase.models import _validate as val
from chase.models.params import CascadeGains, QuadrotorParams

INNER_DT_MAX = 0.01  # s: the attitude loop's design rate is 100 Hz


@dataclass(frozen=True)
class QuadrotorTargetParams:
    """Table ``[target]`` with ``model = "quadrotor"``: vehicle, attitude loop and inner rate.

    The vehicle fields are :class:`chase.models.QuadrotorParams` (the 0.18 kg frame
    of the defaults; 5.2 prints no numbers), the loop fields
    :class:`chase.models.CascadeGains`' attitude part (its position gains are
    unused: the behaviour is the outer loop).
    ``compensate_tilt`` defaults to True here, unlike the thesis' ``u1 = m (g + a_z)``:
    a behaviour's acceleration command has no position loop behind it to
    correct the sag of ``g (1 - cos(tilt))``, 0.8 m/s^2 at 4 m/s^2 sideways.
    ``a_min`` / ``a_max`` optionally box the desired acceleration per world
    axis before the cascade (thesis 5.8.2 gives the target's limits that way);
    unset, the cascade's tilt and rotor limits are the only ones.
    """

    mass: float = 0.18  # kg
    arm: float = 0.086  # m
    inertia: tuple[float, float, float] = (2.5e-4, 2.32e-4, 3.738e-4)  # kg m^2
    drag_ratio: float = 0.01  # m
    f_max: float = 2.5  # N per rotor
    g: float = 9.81  # m/s^2
    kp_att: tuple[float, float, float] = (400.0, 400.0, 100.0)  # 1/s^2, roll, pitch, yaw
    kd_att: tuple[float, float, float] = (36.0, 36.0, 18.0)  # 1/s, roll, pitch, yaw
    tilt_max: float = 0.6  # rad, desired roll and pitch clip
    compensate_tilt: bool = True  # thrust / (cos(roll) cos(pitch)); False: the thesis' u1
    yaw: float = 0.0  # rad, held heading (the behaviours command only a translation)
    inner_dt: float = INNER_DT_MAX  # s, longest inner step of the cascade and RK4
    a_min: tuple[float, float, float] | None = None  # m/s^2, per world axis; None: no box
    a_max: tuple[float, float, float] | None = None  # m/s^2, per world axis; None: no box

    def __post_init__(self) -> None:
        self.vehicle()
        self.gains()
        val.finite("yaw", self.yaw)
        val.in_range("inner_dt", self.inner_dt, 0.0, INNER_DT_MAX, open_lo=True)
        if (self.a_min is None) != (self.a_max is None):
            raise ValueError("a_min: give both a_min and a_max, or neither")
        if self.a_min is not None and self.a_max is not None:
            lo, hi = val.vector("a_min", self.a_min, 3), val.vector("a_max", self.a_max, 3)
            for i, axis in enumerate("xyz"):
                val.interval(f"a[{axis}]", (lo[i], hi[i]), contains_zero=True)

    def vehicle(self) -> QuadrotorParams:
        """The physical parameters (validated by :class:`chase.models.QuadrotorParams`)."""
        return QuadrotorParams(mass=self.mass, arm=self.arm, inertia=self.inertia, drag_ratio=self.drag_ratio,
                               f_max=self.f_max, g=self.g)

    def gains(self) -> CascadeGains:
        """The attitude loop (validated by :class:`chase.models.CascadeGains`)."""
        return CascadeGains(kp_att=self.kp_att, kd_att=self.kd_att, tilt_max=self.tilt_max,
                            compensate_tilt=self.compensate_tilt)
