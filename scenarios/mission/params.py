"""Parameters of the chapter 7 countermeasure mission (thesis 7.2, 7.5, 7.6)."""
from __future__ import annotations

from dataclasses import dataclass

from chase.models import _validate as val
from chase.models.params import ProjectileParams

RULES = ("dwell", "capture", "projectile")
"""Ways a tracked target is neutralised: (7.7), 7.6.1's 2 m capture, 7.6.3's net projectile."""


@dataclass(frozen=True)
class MissionParams:
    """Decision score, neutralisation rules and projectile of the mission.

    The thesis gives no facility position, no ``d_eng``, ``d_fo``, ``t_fo`` and no
    weights. The defaults are ours: a facility at ``[40, 120, 0]`` m, an engagement range
    of 20 m, thresholds that put the 7.6.1 intruders' terms near 1 (they start
    66-102 m and 22-34 s from the facility), equal weights. With them the 7.6.1
    start selects target 1, then 2, then 3, the thesis' order.

    Rules (any subset of :data:`RULES`, each neutralising on its own):
    ``"dwell"`` the tracked target is neutralised after ``d < d_eng`` for
    ``dwell_time`` s without a break (7.7, the launch "mimicked" as instant);
    ``"capture"`` it is neutralised when ``d <= capture_radius`` (7.6.1);
    ``"projectile"`` a net projectile is launched when ``d <= projectile.launch_range``
    and neutralises the target if its net deploys (``projectile.capture_radius``,
    7.5, 7.6.3); after a miss the next launch waits ``reload_time``.
    """

    facility: tuple[float, float, float] = (40.0, 120.0, 0.0)  # m, protected facility (x_f, y_f, z_f)
    d_eng: float = 20.0  # m, engagement range d_eng (7.4a), (7.7)
    d_fo: float = 100.0  # m, facility distance threshold d_fo (7.4b)
    t_fo: float = 30.0  # s, facility time threshold t_fo (7.4c)
    w_d: float = 1.0 / 3.0  # -, weight of the UAV-target distance (7.5)
    w_f: float = 1.0 / 3.0  # -, weight of the target-facility distance (7.5)
    w_t: float = 1.0 / 3.0  # -, weight of the target's time to the facility (7.5)
    speed_floor: float = 0.1  # m/s, guards (7.2) against a hovering target: t_f = d_f / max(|v|, floor)
    dwell_time: float = 5.0  # s, time inside d_eng that launches the countermeasure (7.7)
    capture_radius: float = 2.0  # m, UAV-target distance that captures (7.6.1)
    facility_radius: float = 5.0  # m, an intruder this close to the facility has reached it (ours)
    rules: tuple[str, ...] = ("dwell", "capture")
    projectile: ProjectileParams = ProjectileParams()
    projectile_dt: float = 0.02  # s, largest integration step of the projectile inside the mission loop
    reload_time: float = 2.0  # s, wait after a miss before the next launch
    flight_time_max: float = 20.0  # s, a projectile still flying after this has missed
    open_time: float = 1.0  # s, a projectile whose range grew for this long has missed

    def __post_init__(self) -> None:
        object.__setattr__(self, "facility", tuple(val.vector("facility", self.facility, 3).tolist()))
        for name in ("d_eng", "d_fo", "t_fo", "speed_floor", "dwell_time", "capture_radius",
                     "projectile_dt", "flight_time_max", "open_time"):
            val.positive(name, getattr(self, name))
        for name in ("w_d", "w_f", "w_t", "facility_radius", "reload_time"):
            val.nonnegative(name, getattr(self, name))
        if self.w_d + self.w_f + self.w_t <= 0.0:
            raise ValueError("w_d: the weights w_d, w_f, w_t must not all be 0")
        rules = (self.rules,) if isinstance(self.rules, str) else tuple(self.rules)
        if not rules or len(set(rules)) != len(rules) or any(r not in RULES for r in rules):
            raise ValueError(f"rules: must be distinct names from {', '.join(RULES)}, got {list(rules)!r}")
        object.__setattr__(self, "rules", rules)
        if not isinstance(self.projectile, ProjectileParams):
            raise ValueError(f"projectile: must be a ProjectileParams, got {type(self.projectile).__name__}")
