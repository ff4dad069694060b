"""Your own controller or target behaviour joins the scenario files without editing chase.

Two ways: ``chase.register`` in your process, or an installed package that declares an entry point in
the groups ``chase.controllers`` / ``chase.behaviours``. Both are exercised from code that lives outside
the chase package (a module written into a temporary folder) and run from a scenario file.
"""
from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest
import tomllib

import chase
from chase.scenarios.config import registry
from chase.scenarios.config.toml_writer import dumps
from tests.support import ROOT

PLUGIN = textwrap.dedent('''
    """A user's package: a line-of-sight controller and a target that brakes."""
    from dataclasses import dataclass

    import numpy as np

    import chase


    @dataclass(frozen=True)
    class LineOfSightParams:
        gain: float = 0.8  # 1/s

        def __post_init__(self):
            if not self.gain > 0:
                raise ValueError(f"gain: must be > 0, got {self.gain!r}")


    class LineOfSight:
        def __init__(self, params, model, dt):
            self.params, self.v_max, self.plan_dt = params, model.params.v_max, dt
            self.solves = 0

        def solve(self, obs, time_limit=None):
            self.solves += 1
            los = obs.opponent_pos[0] - obs.team_pos[obs.index]
            u = self.params.gain * (self.v_max * los / np.linalg.norm(los) - obs.team_vel[obs.index])
            return chase.Solution(u=u, cost=0.0, success=True, status="ok", iterations=0, solve_time=0.0)


    @dataclass(frozen=True)
    class BrakeParams:
        rate: float = 0.5  # 1/s


    class Brake:
        def __init__(self, params):
            self.params = params

        def command(self, obs):
            return -self.params.rate * np.asarray(obs.team_vel[obs.index])


    CONTROLLER = (LineOfSightParams, lambda p, ctx: LineOfSight(p, ctx.model, ctx.dt_ctrl))
    BEHAVIOUR = (BrakeParams, lambda p, ctx: Brake(p))
''')


def _scenario_file(folder: Path) -> Path:
    table = tomllib.loads((ROOT / "scenarios" / "data" / "demo-pursuit.toml").read_text())
    table["uav"]["controller"] = {"type": "line_of_sight", "gain": 1.2}
    table["target"]["behaviour"] = {"type": "brake", "rate": 0.3}
    path = folder / "mine.toml"
    path.write_text(dumps(table))
    return path


@pytest.fixture
def plugin_folder(tmp_path: Path) -> Path:
    (tmp_path / "my_plugin.py").write_text(PLUGIN)
    return tmp_path


def test_register_adds_a_controller_and_a_behaviour_a_scenario_file_names(plugin_folder, monkeypatch):
    monkeypatch.syspath_prepend(str(plugin_folder))
    # register() writes into the process-wide tables: put them back after the test.
    monkeypatch.setattr(registry.CONTROLLERS, "_entries", dict(registry.CONTROLLERS._entries))
    monkeypatch.setattr(registry.BEHAVIOURS, "_entries", dict(registry.BEHAVIOURS._entries))
    import my_plugin

    chase.register("controller", "line_of_sight", *my_plugin.CONTROLLER)
    chase.register("behaviour", "brake", *my_plugin.BEHAVIOUR)
    run = chase.run(_scenario_file(plugin_folder), quick=True)
    assert run.scenario.uav[0].controller.params == my_plugin.LineOfSightParams(gain=1.2)
    assert run.metrics["solver_solves"] == run.metrics["steps"] // round(run.scenario.dt_ctrl / run.scenario.dt_sim)
    assert run.metrics["solver_failures"] == 0
    speed = abs(run.result.target_vel[:, 0]).max(axis=1)
    assert speed[-1] < speed[0]  # the target brakes
    with pytest.raises(ValueError, match="gain: must be > 0"):
        chase.load_scenario(_scenario_file(plugin_folder), ["uav.controller.gain=-1"])


@pytest.mark.parametrize("args, match", [
    (("planner", "x", object, lambda p, c: None), "kind: must be one of controller, behaviour"),
    (("controller", "not a name", object, lambda p, c: None), "name: must be an identifier"),
    (("controller", "x", dict, lambda p, c: None), "params: must be a dataclass type"),
    (("controller", "minmax", chase.TrackerParams, lambda p, c: None), "exists already"),
])
def test_register_rejects_bad_entries_in_one_line(args, match):
    with pytest.raises(ValueError, match=match):
        chase.register(*args)


def test_an_installed_plugin_is_found_by_its_entry_point(plugin_folder):
    """A distribution on the path declares entry points: ``chase run`` finds them, no registration."""
    info = plugin_folder / "my_plugin-1.0.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: my-plugin\nVersion: 1.0\n")
    (info / "entry_points.txt").write_text("[chase.controllers]\nline_of_sight = my_plugin:CONTROLLER\n\n"
                                           "[chase.behaviours]\nbrake = my_plugin:BEHAVIOUR\n")
    path = _scenario_file(plugin_folder)
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(plugin_folder), *sys.path])}
    listed = subprocess.run([sys.executable, "-c", "from chase.scenarios.config import registry; "
                             "print('line_of_sight' in registry.CONTROLLERS, sorted(registry.BEHAVIOURS)[:1])"],
                            capture_output=True, text=True, env=env, cwd=plugin_folder)
    assert listed.stdout.split()[0] == "True", listed.stderr
    done = subprocess.run([sys.executable, "-m", "chase", "run", str(path), "--quick", "--out", "out"],
                          capture_output=True, text=True, env=env, cwd=plugin_folder)
    assert done.returncode == 0, done.stderr
    assert (plugin_folder / "out" / "metrics.json").is_file()
    broken = path.read_text().replace('type = "line_of_sight"', 'type = "line_of_slight"')
    path.write_text(broken)
    bad = subprocess.run([sys.executable, "-m", "chase", "run", str(path), "--quick"], capture_output=True,
                         text=True, env=env, cwd=plugin_folder)
    assert bad.returncode == 2 and "line_of_sight" in bad.stderr  # the plugin's name is among the known ones
