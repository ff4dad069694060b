"""The front door's functions: solve one problem, run a scenario, run a campaign or a comparison, add a component.

Everything here is a thin, documented entry to the layers below (:mod:`chase.scenarios`,
:mod:`chase.solvers`, :mod:`chase.ocp`, :mod:`chase.models`); ``import chase`` offers these
names with the models and problems (``chase.__all__``).
"""
from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from chase.ocp.nlp.solution import Solution
from chase.scenarios.analysis.extensions import extra_plots, run_metrics
from chase.scenarios.analysis.output import write_run
from chase.scenarios.analysis.plots import save_plots
from chase.scenarios.campaigns import compare as pairwise
from chase.scenarios.campaigns.monte_carlo import monte_carlo as campaign
from chase.scenarios.campaigns.table_7_1 import is_mission_scenario, run_comparison
from chase.scenarios.config import registry
from chase.scenarios.config.build import run_scenario
from chase.scenarios.config.scenario import Scenario, load_scenario, scenario_names
from chase.scenarios.problems.solve import prepare, problem_names
from chase.scenarios.sim.engine import ClosedLoopResult
from chase.scenarios.sim.progress import time_bar
from chase.solvers import interrupts

KINDS = {"controller": registry.CONTROLLERS, "behaviour": registry.BEHAVIOURS}
"""What :func:`register` adds to: a UAV's ``[uav.controller]`` or a target's ``[target.behaviour]``."""


def _plain(value: Any) -> Any:
    """The JSON shape of keyword arguments: arrays and tuples as lists, numpy scalars as numbers."""
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, (np.floating, np.integer, np.bool_)):
        return value.item()
    if isinstance(value, Mapping):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    return value


def solve(problem: str, doc: Mapping[str, Any] | None = None, /, **keys: Any) -> Solution:
    """Solve one optimal-control problem from its input, as ``chase solve`` does.

    Parameters
    ----------
    problem : str
        ``"minmax"`` (the two-step tracker, thesis 3.12-3.15), ``"evader"`` (the smart
        target, 3.16-3.23), ``"altitude"`` (the (6.16) altitude OCP), ``"nmpc"`` (7.8-7.10)
        or ``"coop"`` (one UAV of the cooperative team, 6.14).
    doc : mapping, optional
        The same object as ``chase solve``'s JSON input (``chase solve --help``; the keys of each
        problem are in :mod:`chase.scenarios.problems`).
    **keys
        Its top-level keys instead (``uav=..., target=..., params=..., solver=...``);
        numpy arrays are accepted wherever the JSON has an array.

    Returns
    -------
    Solution
        ``u`` (m/s^2), ``cost``, ``success``, ``status``, ``iterations``, ``solve_time`` (s),
        the plans and the problem's extras; a failed solve is returned, not raised.

    Raises
    ------
    ValueError
        A malformed input; the one-line message names the key.
    """
    if doc is not None and keys:
        raise ValueError("solve: give the input as one mapping or as keyword arguments, not both")
    _, run = prepare(problem, _plain(dict(doc if doc is not None else keys)))
    return run()


@dataclass(frozen=True)
class Run:
    """One closed loop of a scenario and what it produced (:func:`run`).

    Attributes
    ----------
    scenario : Scenario
        The resolved, validated scenario that ran.
    result : ClosedLoopResult
        The preallocated arrays (states, commands, solve times), events and solver statistics.
    metrics : dict
        Everything ``metrics.json`` holds: the generic metrics and the chapter's own.
    """

    scenario: Scenario
    result: ClosedLoopResult
    metrics: dict[str, Any] = field(repr=False)

    def write(self, folder: str | Path) -> list[Path]:
        """Write ``chase run``'s folder: ``metrics.json``, ``units.json``, ``log.npz``, ``scenario.toml``, figures."""
        return write_run(Path(folder), self.scenario, self.result, self.metrics)

    def figures(self, folder: str | Path) -> list[Path]:
        """Save the run's figures (PNG) into ``folder``; returns their paths."""
        folder = Path(folder)
        folder.mkdir(parents=True, exist_ok=True)
        return [*save_plots(self.result, folder, self.scenario.name, self.scenario.metrics),
                *extra_plots(self.scenario, self.result, folder)]


def run(scenario: Scenario | str | Path, overrides: Sequence[str] = (), *, seed: int | None = None,
        quick: bool = False, progress: bool = False) -> Run:
    """Fly a scenario's closed loop and compute its metrics, as ``chase run`` does (nothing is written).

    Parameters
    ----------
    scenario : Scenario, str or Path
        A loaded :class:`Scenario`, a bundled scenario's name (:func:`list_scenarios`) or a ``.toml`` file.
    overrides : sequence of str
        ``"dotted.key=value"`` changes, as ``chase run --set`` (a name or file only).
    seed, quick
        As :func:`load_scenario` (a name or file only).
    progress : bool
        A progress bar of the simulated time on stderr (off by default).
    """
    if not isinstance(scenario, Scenario):
        scenario = load_scenario(scenario, list(overrides), seed=seed, quick=quick)
    elif overrides or seed is not None or quick:
        raise ValueError("run: overrides, seed and quick apply to a scenario name or file; "
                         "change a loaded Scenario with load_scenario or dataclasses.replace")
    with interrupts.handled():  # a Ctrl-C inside a CasADi solve stops the run instead of failing the solve
        with time_bar(f"run {scenario.name}", progress) as bar:
            result = run_scenario(scenario, bar)
    return Run(scenario, result, run_metrics(scenario, result))


def list_scenarios() -> dict[str, str]:
    """The bundled scenarios: name -> the first line of its description (``chase list``)."""
    return dict(scenario_names())


def monte_carlo(scenario: str | Path, out: str | Path | None = None, *, runs: int | None = None,
                seed: int | None = None, workers: int = 1, executor: str = "local", scheduler: str | None = None,
                resume: bool = False, quick: bool = False, progress: bool = False) -> dict[str, Any]:
    """Run the Monte Carlo campaign of a scenario's ``[campaign]`` table, as ``chase mc`` does.

    The runs are committed to ``out/runs.sqlite`` as they finish (``resume=True`` continues a
    campaign); the summary, ``runs.csv``, the histograms and the chapter's tables are written
    beside it. Returns the summary: per variant, the ok and failed counts and each metric's
    statistics. A component added with :func:`register` is known to this process only: use
    ``workers=1`` for it, or install it as a plugin (entry point) for parallel workers.
    ``executor="dask"`` runs on a ``LocalCluster``, or with ``scheduler="tcp://HOST:PORT"`` on a running
    Dask cluster (``docs/distributed.md``); runs the cluster loses raise
    :class:`chase.scenarios.campaigns.runner.RunsLost` once the others are stored, and ``resume=True``
    completes them. ``progress=True`` draws a bar of the runs on stderr.
    """
    with interrupts.handled():
        summary, _ = campaign(scenario, out, runs=runs, seed=seed, workers=workers, executor=executor,
                              scheduler=scheduler, resume=resume, quick=quick, progress=progress)
    return summary


def compare(scenario: str | Path, controllers: Sequence[str], out: str | Path | None = None, *, runs: int | None = None,
            seed: int | None = None, quick: bool = False, overrides: Sequence[str] = (), workers: int = 1,
            resume: bool = False, progress: bool = False) -> Any:
    """Compare controllers on one scenario, as ``chase compare`` does.

    On a chapter 7 mission scenario this is Table 7.1: one paired campaign, run ``i`` of every
    controller (``nmpc``, ``gradient``, ``gradient_open_loop``, ``sampling``) from the same
    randomised start, written to ``out`` and returned as a
    :class:`~chase.scenarios.campaigns.table_7_1.Comparison` (``.text`` is the table and its
    verdicts). On any other scenario, two names (tracker backends ``opti``/``sampling`` or
    controller types) are flown ``runs`` times each and returned as a
    :class:`~chase.scenarios.campaigns.compare.Comparison`, written to ``out`` when given.
    ``progress=True`` draws a bar on stderr: of the campaign's runs, or of the simulated time flown.
    """
    name = str(scenario)
    if is_mission_scenario(name):
        folder = Path(out) if out is not None else Path("out") / f"{Path(name).stem}-compare"
        with interrupts.handled():
            return run_comparison(name, list(controllers), folder, runs=runs, seed=seed, quick=quick,
                                  overrides=tuple(overrides), workers=workers, resume=resume, progress=progress)
    names = tuple(controllers)
    if len(names) != 2:
        raise ValueError(f"controllers: a comparison outside a mission takes two names, got {list(names)}")
    with interrupts.handled(), time_bar(f"compare {Path(name).stem}", progress) as bar:
        result = pairwise.compare(name, (names[0], names[1]), runs=runs or 1, seed=seed, quick=quick,
                                  overrides=tuple(overrides), progress=bar)
    if out is not None:
        pairwise.write_comparison(Path(out), result, load_scenario(name, list(overrides), seed=seed, quick=quick).name)
    return result


def register(kind: str, name: str, params: type, build: Callable[[Any, registry.BuildContext], Any], *,
             replace: bool = False) -> None:
    """Add a controller or a target behaviour that scenario files can name, without editing chase.

    Parameters
    ----------
    kind : str
        ``"controller"`` (``[uav.controller] type = name``) or ``"behaviour"``
        (``[target.behaviour] type = name``).
    name : str
        The ``type`` a scenario file uses.
    params : type
        A frozen dataclass whose fields are the table's other keys; it validates itself in
        ``__post_init__`` (a one-line ``ValueError`` naming the field).
    build : callable
        ``build(params, ctx) -> component``; ``ctx`` is a :class:`BuildContext` (the agent's
        index, its built model, ``dt_ctrl``, its own seeded ``rng``, the loop's ``shared``
        dict). A controller has ``plan_dt`` and ``solve(obs, time_limit=None) -> Solution``; a
        behaviour ``command(obs) -> (3,)`` (``scenarios/README.md``, "Contracts").
    replace : bool
        Allow replacing a component of the same name.

    Components registered here are known to this process; installed packages declare theirs
    under the entry-point groups ``chase.controllers`` and ``chase.behaviours`` (an
    :class:`Entry` or a ``(params, build)`` pair), which every process finds.
    """
    if kind not in KINDS:
        raise ValueError(f"kind: must be one of {', '.join(KINDS)}, got {kind!r}")
    if not isinstance(name, str) or not name.isidentifier():
        raise ValueError(f"name: must be an identifier (letters, digits, underscores), got {name!r}")
    if not (isinstance(params, type) and dataclasses.is_dataclass(params)):
        raise ValueError(f"params: must be a dataclass type, got {params!r}")
    if not callable(build):
        raise ValueError(f"build: must be callable as build(params, ctx), got {build!r}")
    table = KINDS[kind]
    if name in table and not replace:
        raise ValueError(f"name: a {kind} {name!r} exists already (pass replace=True to replace it)")
    table[name] = registry.Entry(params, build)


def list_problems() -> tuple[str, ...]:
    """The problems :func:`solve` takes."""
    return problem_names()
