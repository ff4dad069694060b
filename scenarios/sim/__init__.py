"""The simulation engine: plants, events, sensing, wind and the closed loop that steps them.

It knows no chapter: a team, a mission or a wind field plug in as a
:class:`~chase.scenarios.sim.extension.LoopExtension`.
"""
