"""The task every campaign runs: one seeded closed loop of a scenario file and its metrics.

The scenario's ``[campaign]`` table
(:mod:`chase.scenarios.config.campaign`) declares the randomised initial conditions and the variants;
each run is the engine's own ``load -> --set overrides -> closed loop -> metrics`` with the run's
seed, so a stored run is reproduced exactly by ``chase run NAME --seed SEED --set ...`` with the
overrides stored beside it.
"""
from __future__ import annotations

from pathlib import Path
from typing import Any

from chase.scenarios.analysis.extensions import run_metrics
from chase.scenarios.config import toml_writer
from chase.scenarios.config.build import run_scenario
from chase.scenarios.config.campaign import CampaignSpec, Override
from chase.scenarios.config.scenario import read_table, resolve_path, scenario_from_table

MAIN_METRICS = ("dist_area", "dist_mean", "dist_min", "frac_in_range", "control_effort", "path_length",
                "breakaway_intercepted", "breakaway_frac_cluster_in_view")
"""Histograms drawn when the ``[campaign]`` table names none (those the run produced)."""


def read_scenario_file(source: str | Path) -> tuple[dict[str, Any], dict[str, Any] | None]:
    """The scenario table without its ``[campaign]`` table, and that table (``None`` if absent)."""
    table = read_table(resolve_path(source))
    return table, table.pop("campaign", None)


def override_text(key: str, value: Any) -> str:
    """``key=value`` with ``value`` as a TOML literal, the form ``--set`` and the loader take."""
    head, sep, literal = toml_writer.dumps({"x": value}).partition(" = ")
    if head != "x" or not sep or "\n" in literal.strip():
        raise ValueError(f"{key}: {value!r} cannot be written as a one-line override")
    return f"{key}={literal.strip()}"


def _scenario(source: str, overrides: tuple[Override, ...], seed: int, quick: bool):
    table, _ = read_scenario_file(source)
    return scenario_from_table(table, [override_text(k, v) for k, v in overrides], seed=seed, quick=quick)


def run_engine(source: str, overrides: tuple[Override, ...], seed: int, quick: bool) -> dict[str, float | str]:
    """One campaign run: the scenario with ``overrides`` and ``seed``, closed loop, metrics (as ``chase run``'s)."""
    scenario = _scenario(source, overrides, seed, quick)
    result = run_scenario(scenario)
    return run_metrics(scenario, result)


def check_variants(source: str, spec: CampaignSpec, seed: int, quick: bool) -> None:
    """Validate every variant with the randomised keys at their centres, before any run starts.

    A key the scenario does not have, or a variant value it rejects, is a mistake in the file
    (exit 2); a value that only some draws push out of range is left to fail those runs.
    """
    centre = tuple((key, dist.centre()) for key, dist in spec.randomise)
    for name, overrides in spec.variants:
        try:
            _scenario(source, centre + overrides, seed, quick)
        except ValueError as exc:
            raise ValueError(f"campaign.variants.{name} (randomised keys at their centres): {exc}") from None
