"""Where a closed loop's time goes, by component: one full-length run of each named scenario under cProfile.

    python benchmarks/profile_runs.py ch5-adaptive ch6-breakaway ...

Prints, per scenario, the run's wall and CPU time and the cumulative seconds of each component of
:data:`COMPONENTS` (a component includes what is nested in it: the NLP calls sit inside the multi-start
and the altitude problem). The table in ``benchmarks/README.md`` ("Where the full report's CPU goes")
came from it.
"""
from __future__ import annotations

import cProfile
import json
import pstats
import sys
import time

from chase.scenarios.analysis.extensions import run_metrics
from chase.scenarios.config.build import run_scenario
from chase.scenarios.config.scenario import load_scenario

COMPONENTS = (  # label, file, function
    ("NLP solver calls", "compiled.py", "solve"),
    ("min-max multi-start (incl. its NLP)", "minmax_nlp.py", "solve"),
    ("altitude problem (incl. its NLP)", "multi_target.py", "solve"),
    ("NMPC / gradient (incl. NLP)", "horizon.py", "solve"),
    ("team layer", "coordinator.py", "commands"),
    ("quadrotor plant", "quadrotor_plant.py", "step"),
    ("point-mass plants", "agents.py", "step"),
    ("JSBSim plant", "jsbsim_plant.py", "step"),
    ("events", "events.py", "check"),
    ("metrics", "extensions.py", "run_metrics"),
)


def profile(name: str) -> dict[str, float]:
    """Run ``name`` once under cProfile: wall and CPU seconds, and each component's cumulative seconds."""
    scenario = load_scenario(name)
    profiler = cProfile.Profile()
    wall, cpu = time.perf_counter(), time.process_time()
    profiler.enable()
    run_metrics(scenario, run_scenario(scenario))
    profiler.disable()
    out = {"wall": time.perf_counter() - wall, "cpu": time.process_time() - cpu}
    stats = pstats.Stats(profiler).stats  # type: ignore[attr-defined]
    for label, file, function in COMPONENTS:
        out[label] = sum(v[3] for (f, _, n), v in stats.items() if f.endswith(file) and n == function)
    return out


if __name__ == "__main__":
    for scenario_name in sys.argv[1:]:
        print(scenario_name, json.dumps({k: round(v, 2) for k, v in profile(scenario_name).items()}), flush=True)
