"""chase: CasADi optimal control for fixed-wing UAVs that track and intercept evasive targets.

Three uses, one namespace::

    import chase

    sol = chase.solve("minmax", uav={...}, target={...}, params={...})      # one optimal-control problem
    run = chase.run("ch5-evasive", ["uav.safety.d_safe=12"], quick=True)    # one closed loop of a scenario
    summary = chase.monte_carlo("ch5-adaptive", "out/mc", runs=4)           # a Monte Carlo campaign

and the models and problems to build your own: ``chase.FixedWing``, ``chase.MinMaxTracker``,
``chase.NMPC``, ``chase.GradientOC``, ... (``chase.__all__``). Your own controller or target
behaviour joins the scenario files with :func:`chase.register` or an entry point
(``chase.controllers``, ``chase.behaviours``). Attributes load on first use, so ``import chase``
imports neither CasADi nor matplotlib.
"""
from __future__ import annotations

from typing import TYPE_CHECKING

from chase._lazy import lazy_attributes

#: The version of chase (PEP 440), the one the distribution ``chase-uav`` carries.
__version__ = "0.2.0"

_EXPORTS = {
    # the front door
    "solve": "chase.api",
    "run": "chase.api",
    "Run": "chase.api",
    "monte_carlo": "chase.api",
    "compare": "chase.api",
    "register": "chase.api",
    "list_scenarios": "chase.api",
    "list_problems": "chase.api",
    "load_scenario": "chase.scenarios.config.scenario",
    "Scenario": "chase.scenarios.config.scenario",
    "ClosedLoopResult": "chase.scenarios.sim.engine",
    "Solution": "chase.ocp.nlp.solution",
    "Observation": "chase.solvers.observation",
    "BuildContext": "chase.scenarios.config.registry",
    "Entry": "chase.scenarios.config.registry",
    # models
    "FixedWing": "chase.models.fixed_wing",
    "FixedWingParams": "chase.models.params",
    "GroundTarget": "chase.models.ground_target",
    "GroundTargetParams": "chase.models.params",
    "AgileTarget": "chase.models.agile_target",
    "AgileTargetParams": "chase.models.params",
    "Quadrotor": "chase.models.quadrotor",
    "QuadrotorParams": "chase.models.params",
    "GustParams": "chase.models.params",
    "ProjectileParams": "chase.models.params",
    # problems, built once and solved many times
    "MinMaxTracker": "chase.ocp.minmax.tracker",
    "TrackerParams": "chase.ocp.minmax.tracker_stage",
    "EvaderMaximiser": "chase.ocp.minmax.evader",
    "EvaderParams": "chase.ocp.minmax.evader",
    "AltitudeOCP": "chase.ocp.altitude.problem",
    "AltitudeParams": "chase.ocp.altitude.params",
    "CooperativeTracker": "chase.ocp.cooperative.problem",
    "CooperativeParams": "chase.ocp.cooperative.params",
    "NMPC": "chase.ocp.horizon.nmpc",
    "NMPCParams": "chase.ocp.horizon.nmpc",
    "GradientOC": "chase.solvers.gradient_oc",
    "GradientOCParams": "chase.solvers.params",
    "RandomShooting": "chase.solvers.random_shooting",
    "RandomShootingParams": "chase.solvers.params",
    "SamplingTracker": "chase.solvers.sampling",
    "SamplingEvader": "chase.solvers.sampling",
    "SamplingParams": "chase.solvers.params",
    "Backend": "chase.ocp.nlp.backend",
}
__all__ = ["__version__", *sorted(_EXPORTS)]
__getattr__, __dir__ = lazy_attributes(globals(), _EXPORTS)

if TYPE_CHECKING:
    from chase.api import Run, compare, list_problems, list_scenarios, monte_carlo, register, run, solve
    from chase.models.agile_target import AgileTarget
    from chase.models.fixed_wing import FixedWing
    from chase.models.ground_target import GroundTarget
    from chase.models.params import (
        AgileTargetParams,
        FixedWingParams,
        GroundTargetParams,
        GustParams,
        ProjectileParams,
        QuadrotorParams,
    )
    from chase.models.quadrotor import Quadrotor
    from chase.ocp.altitude.params import AltitudeParams
    from chase.ocp.altitude.problem import AltitudeOCP
    from chase.ocp.cooperative.params import CooperativeParams
    from chase.ocp.cooperative.problem import CooperativeTracker
    from chase.ocp.horizon.nmpc import NMPC, NMPCParams
    from chase.ocp.minmax.evader import EvaderMaximiser, EvaderParams
    from chase.ocp.minmax.tracker import MinMaxTracker
    from chase.ocp.minmax.tracker_stage import TrackerParams
    from chase.ocp.nlp.backend import Backend
    from chase.ocp.nlp.solution import Solution
    from chase.scenarios.config.registry import BuildContext, Entry
    from chase.scenarios.config.scenario import Scenario, load_scenario
    from chase.scenarios.sim.engine import ClosedLoopResult
    from chase.solvers.gradient_oc import GradientOC
    from chase.solvers.observation import Observation
    from chase.solvers.params import GradientOCParams, RandomShootingParams, SamplingParams
    from chase.solvers.random_shooting import RandomShooting
    from chase.solvers.sampling import SamplingEvader, SamplingTracker
