"""The chapter 7 countermeasure mission: target selection, neutralisation, falling targets.

One idea per module: :mod:`.params` (validated parameters), :mod:`.score`
(decision score (7.1)-(7.6)), :mod:`.net` (the net projectile flown inside the
loop), :mod:`.fall` (ballistic fall), :mod:`.events` (the log) and
:mod:`.state_machine` (:class:`Mission`, which the closed loop steps; its
docstring shows the wiring).
"""
from __future__ import annotations

from typing import TYPE_CHECKING

from chase._lazy import lazy_attributes

_EXPORTS = {
    "KINDS": "chase.scenarios.mission.events",
    "MissionEvent": "chase.scenarios.mission.events",
    "ballistic_fall": "chase.scenarios.mission.fall",
    "NetProjectile": "chase.scenarios.mission.net",
    "RULES": "chase.scenarios.mission.params",
    "MissionParams": "chase.scenarios.mission.params",
    "decision_scores": "chase.scenarios.mission.score",
    "select_target": "chase.scenarios.mission.score",
    "Mission": "chase.scenarios.mission.state_machine",
}
__all__ = sorted(_EXPORTS)
__getattr__, __dir__ = lazy_attributes(globals(), _EXPORTS)

if TYPE_CHECKING:
    from chase.scenarios.mission.events import KINDS, MissionEvent
    from chase.scenarios.mission.fall import ballistic_fall
    from chase.scenarios.mission.net import NetProjectile
    from chase.scenarios.mission.params import RULES, MissionParams
    from chase.scenarios.mission.score import decision_scores, select_target
    from chase.scenarios.mission.state_machine import Mission
