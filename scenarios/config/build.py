"""From a validated scenario (:class:`~chase.scenarios.config.scenario.Scenario`) to a runnable closed loop.

Randomness: the scenario seed spawns four independent streams (sensing,
UAVs, targets, wind turbulence), the UAVs' and targets' each spawning one per
agent, so adding a target does not change the UAVs' streams and every
component gets its own generator.

A UAV's controller is wrapped by its chapter 5 layers, innermost first: the
adaptive layer (bounds set before each solve), then the safety layer, which
overrides everything below it while a target threatens to come too close.
"""
from __future__ import annotations

import numpy as np

from chase.scenarios.config import registry
from chase.scenarios.config.scenario import Scenario, TargetSpec, UavSpec
from chase.scenarios.mission.loop import MissionSupervisor
from chase.scenarios.sim.airframe_log import AirframeRecorder
from chase.scenarios.sim.engine import ClosedLoop, ClosedLoopResult, Evader, ProgressCallback, Pursuer
from chase.scenarios.sim.events import EventMonitor
from chase.scenarios.sim.extension import LoopExtension
from chase.scenarios.sim.sensing import TargetSensor
from chase.scenarios.sim.wind import WindField
from chase.scenarios.team.coordinator import TeamCoordinator
from chase.solvers.adaptive import AdaptiveLayer
from chase.solvers.receding_horizon import RecedingHorizonDriver, SafeHold
from chase.solvers.safety.layer import SafetyLayer


def _pursuer(spec: UavSpec, index: int, dt_ctrl: float, seq: np.random.SeedSequence, shared: dict) -> Pursuer:
    entry = registry.UAV_MODELS[spec.model]
    model = entry.build(spec.params)
    agent = entry.agent(spec.name, model, spec.pos, spec.vel, entry.project(model))
    own, ref_seq = seq.spawn(2)
    ctx = registry.BuildContext(index, model, dt_ctrl, np.random.default_rng(own), shared)
    controller = registry.CONTROLLERS[spec.controller.type].build(spec.controller.params, ctx)
    layers: list[AdaptiveLayer | SafetyLayer] = []
    if spec.adaptive is not None:
        adapter = registry.ADAPTERS[spec.adaptive.type].build(spec.adaptive.params, ctx)
        controller = AdaptiveLayer(controller, adapter)
        layers.append(controller)
    if spec.safety is not None:
        controller = SafetyLayer(controller, spec.safety, model, dt_ctrl)
        layers.append(controller)
    reference = None
    if spec.driver.reference != "none":
        ref_entry = registry.CONTROLLERS[spec.driver.reference]
        ref_ctx = registry.BuildContext(index, model, dt_ctrl, np.random.default_rng(ref_seq), shared)
        reference = ref_entry.build(ref_entry.params(), ref_ctx).solve
    uy = spec.params.uy
    hold = SafeHold(lateral_accel=min(-uy[0], uy[1]), interval=dt_ctrl, vertical_gain=spec.driver.hold_vertical_gain,
                    normal_limit=model.normal_accel_limit)
    driver = RecedingHorizonDriver(controller, hold, reference=reference, cpu_time_cap=spec.driver.cpu_time_cap)
    return Pursuer(agent, driver, tuple(layers))


def _evader(spec: TargetSpec, index: int, dt_ctrl: float, seq: np.random.SeedSequence, shared: dict) -> Evader:
    entry = registry.TARGET_MODELS[spec.model]
    model = entry.build(spec.params)
    agent = entry.agent(spec.name, model, spec.pos, spec.vel, entry.project(model))
    ctx = registry.BuildContext(index, model, dt_ctrl, np.random.default_rng(seq), shared)
    return Evader(agent, registry.BEHAVIOURS[spec.behaviour.type].build(spec.behaviour.params, ctx))


def build_loop(scenario: Scenario) -> ClosedLoop:
    """The closed loop of ``scenario``, every component freshly built and seeded."""
    sensing, uav_seqs, target_seqs, wind_seq = np.random.SeedSequence(scenario.seed).spawn(4)
    n_steps = int(round(scenario.duration / scenario.dt_sim))
    # One per loop: what cooperating components share (registry.BuildContext.shared).
    shared: dict = {}
    if scenario.team is not None:
        shared["team"] = TeamCoordinator(scenario.team, len(scenario.uav), len(scenario.target),
                                         scenario.uav[0].params, scenario.dt_ctrl, n_steps + 1)
    pursuers = [_pursuer(s, i, scenario.dt_ctrl, q, shared)
                for i, (s, q) in enumerate(zip(scenario.uav, uav_seqs.spawn(len(scenario.uav))))]
    evaders = [_evader(s, j, scenario.dt_ctrl, q, shared)
               for j, (s, q) in enumerate(zip(scenario.target, target_seqs.spawn(len(scenario.target))))]
    sensor = TargetSensor(scenario.sensing, len(evaders), np.random.default_rng(sensing))
    monitor = EventMonitor(scenario.events, scenario.arena, [s.name for s in scenario.uav],
                           [s.name for s in scenario.target])
    # The loop's extensions, in the order the engine calls them: the aircraft's recorder, the wind moves the UAVs after
    # their steps, the team filters the commands, the mission decides on the true states.
    extensions: list[LoopExtension] = []
    aircraft = [i for i, s in enumerate(scenario.uav) if s.model == "jsbsim"]
    if aircraft:  # first, so that it records every sample, also one at which a later extension ends the run
        extensions.append(AirframeRecorder(aircraft, n_steps + 1))
    if scenario.wind is not None:
        extensions.append(WindField(scenario.wind, scenario.dt_sim, n_steps, np.random.default_rng(wind_seq)))
    if scenario.team is not None:
        extensions.append(shared["team"])
    if scenario.mission is not None:
        extensions.append(MissionSupervisor(scenario.mission, scenario.uav[0].name,
                                            [s.name for s in scenario.target], n_steps + 1))
    return ClosedLoop(pursuers, evaders, duration=scenario.duration, dt_ctrl=scenario.dt_ctrl,
                      dt_sim=scenario.dt_sim, sensor=sensor, monitor=monitor, extensions=extensions)


def run_scenario(scenario: Scenario, progress: ProgressCallback | None = None) -> ClosedLoopResult:
    """Build and run ``scenario``; ``progress(t, duration)`` (s) after every plant step when given."""
    return build_loop(scenario).run(progress)
