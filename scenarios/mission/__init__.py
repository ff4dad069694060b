"""The chapter 7 countermeasure mission: target selection, neutralisation, falling targets.

One idea per module: :mod:`.params` (validated parameters), :mod:`.score`
(decision score (7.1)-(7.6)), :mod:`.net` (the net projectile flown inside the
loop), :mod:`.fall` (ballistic fall), :mod:`.events` (the log) and
:mod:`.state_machine` (:class:`Mission`, which the closed loop steps; its
docstring shows the wiring).
"""
from .events import KINDS, MissionEvent
from .fall import ballistic_fall
from .net import NetProjectile
from .params import RULES, MissionParams
from .score import decision_scores, select_target
from .state_machine import Mission

__all__ = [
    "KINDS",
    "RULES",
    "Mission",
    "MissionEvent",
    "MissionParams",
    "NetProjectile",
    "ballistic_fall",
    "decision_scores",
    "select_target",
]
