"""The chapter 7 countermeasure mission: target selection, neutralisation, falling targets.

One idea per module: :mod:`.params` (validated parameters), :mod:`.score`
(decision score (7.1)-(7.6)), :mod:`.net` (the net projectile flown inside the
loop), :mod:`.fall` (ballistic fall), :mod:`.events` (the log) and
:mod:`.state_machine` (:class:`Mission`, which the closed loop steps; its
docstring shows the wiring).
"""
from chase.scenarios.mission.events import KINDS, MissionEvent
from chase.scenarios.mission.fall import ballistic_fall
from chase.scenarios.mission.net import NetProjectile
from chase.scenarios.mission.params import RULES, MissionParams
from chase.scenarios.mission.score import decision_scores, select_target
from chase.scenarios.mission.state_machine import Mission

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
