"""The ``[campaign]`` table of a scenario file and the per-run seeds it implies.

A Monte Carlo campaign (thesis 5.7 and 7.6.2: 100 runs with the initial conditions "randomly
varied within allowable limits") is declared in the scenario file::

    [campaign]
    runs = 100                  # default for ``chase mc --runs``
    seed = 0                    # default for ``chase mc --seed``
    histograms = ["area", "score"]  # metrics to plot (default: a standard set, see campaigns.summary)

    [campaign.randomise]        # scenario key path (as for --set) -> distribution
    "uav[0].pos" = {low = [10, 20, 15], high = [30, 40, 25]}
    "target.vel" = {low = [-8, 4, 0], high = [-4, 10, 0]}
    "uav.controller.gain" = {mean = 4.0, std = 0.3}

    [campaign.variants]         # named override sets, every run executed for each (paired)
    pn3 = {"uav.controller.gain" = 3.0}
    pn5 = {"uav.controller.gain" = 5.0}

Key paths are those of ``--set`` (:mod:`chase.scenarios.config.overrides`) and are applied by the same
function; unquoted dotted keys (TOML nested tables) are flattened to dotted paths. The seed of
run ``i`` depends only on the campaign seed and ``i`` (``SeedSequence(seed).spawn``), and every
variant of run ``i`` gets the same seed and the same sampled initial conditions, so variants are
compared pairwise and results do not depend on worker count or completion order.
"""
from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from chase.models._validate import finite

Override = tuple[str, Any]
"""One dotted-key override, ``("uav.0.pos", [1.0, 2.0, 3.0])``."""

_CAMPAIGN_KEYS = {"runs", "seed", "histograms", "randomise", "variants"}
_SEED_BITS = 63  # run seeds fit SQLite's signed 64-bit INTEGER


def _numbers(path: str, value: Any) -> float | tuple[float, ...]:
    """A finite scalar or a non-empty flat list of finite numbers."""
    if isinstance(value, bool):
        raise ValueError(f"{path}: must be a number or a list of numbers, got {value!r}")
    if isinstance(value, (list, tuple)):
        if not value or any(isinstance(v, (list, tuple, dict, bool)) for v in value):
            raise ValueError(f"{path}: must be a number or a non-empty flat list of numbers, got {value!r}")
        return tuple(finite(f"{path}[{i}]", v) for i, v in enumerate(value))
    return finite(path, value)


def _same_shape(path: str, a: float | tuple[float, ...], b: float | tuple[float, ...]) -> None:
    if np.shape(a) != np.shape(b):
        raise ValueError(f"{path}: both bounds must have the same length, got {np.shape(a)} and {np.shape(b)}")


def _as_value(x: ArrayLike) -> float | list[float]:
    """Plain Python numbers, so the override is JSON- and TOML-serialisable."""
    arr = np.asarray(x, dtype=float)
    return float(arr) if arr.ndim == 0 else [float(v) for v in arr]


@dataclass(frozen=True)
class Uniform:
    """Uniform distribution on ``[low, high]`` (element-wise for vectors)."""

    low: float | tuple[float, ...]  # same units as the scenario key
    high: float | tuple[float, ...]
    path: str = "campaign.randomise"

    def __post_init__(self) -> None:
        _same_shape(self.path, self.low, self.high)
        if np.any(np.asarray(self.low) > np.asarray(self.high)):
            raise ValueError(f"{self.path}: must satisfy low <= high, got low={self.low!r} high={self.high!r}")

    def sample(self, rng: np.random.Generator) -> float | list[float]:
        """One draw with the run's generator."""
        return _as_value(rng.uniform(np.asarray(self.low), np.asarray(self.high)))

    def centre(self) -> float | list[float]:
        """The midpoint, used to check the key against the scenario before a campaign starts."""
        return _as_value((np.asarray(self.low) + np.asarray(self.high)) / 2.0)

    def describe(self) -> dict[str, Any]:
        return {"low": _as_value(self.low), "high": _as_value(self.high)}


@dataclass(frozen=True)
class Normal:
    """Normal distribution ``mean + std * N(0, 1)`` (element-wise for vectors)."""

    mean: float | tuple[float, ...]  # same units as the scenario key
    std: float | tuple[float, ...]  # same units, >= 0
    path: str = "campaign.randomise"

    def __post_init__(self) -> None:
        _same_shape(self.path, self.mean, self.std)
        if np.any(np.asarray(self.std) < 0):
            raise ValueError(f"{self.path}.std: must be >= 0, got {self.std!r}")

    def sample(self, rng: np.random.Generator) -> float | list[float]:
        """One draw with the run's generator."""
        return _as_value(rng.normal(np.asarray(self.mean), np.asarray(self.std)))

    def centre(self) -> float | list[float]:
        """The mean, used to check the key against the scenario before a campaign starts."""
        return _as_value(self.mean)

    def describe(self) -> dict[str, Any]:
        return {"mean": _as_value(self.mean), "std": _as_value(self.std)}


Distribution = Uniform | Normal


def _distribution(path: str, table: Any) -> Distribution:
    if not isinstance(table, Mapping):
        raise ValueError(f"{path}: must be {{low = .., high = ..}} or {{mean = .., std = ..}}, got {table!r}")
    keys = set(table)
    if keys == {"low", "high"}:
        return Uniform(_numbers(f"{path}.low", table["low"]), _numbers(f"{path}.high", table["high"]), path)
    if keys == {"mean", "std"}:
        return Normal(_numbers(f"{path}.mean", table["mean"]), _numbers(f"{path}.std", table["std"]), path)
    raise ValueError(f"{path}: must be {{low = .., high = ..}} or {{mean = .., std = ..}}, got keys {sorted(keys)}")


def _is_distribution(table: Mapping[str, Any]) -> bool:
    """A table naming any bound is a (possibly malformed) distribution, not a nested key."""
    return bool(set(table) & {"low", "high", "mean", "std"})


def _flatten(prefix: str, table: Mapping[str, Any], leaf: Any) -> list[tuple[str, Any]]:
    """Dotted keys of a possibly nested TOML table; ``leaf(table)`` stops the descent."""
    out: list[tuple[str, Any]] = []
    for key, value in table.items():
        dotted = f"{prefix}.{key}" if prefix else str(key)
        if isinstance(value, Mapping) and not leaf(value):
            if not value:
                raise ValueError(f"{dotted}: empty table")
            out.extend(_flatten(dotted, value, leaf))
        else:
            out.append((dotted, value))
    return out


@dataclass(frozen=True)
class CampaignSpec:
    """A validated ``[campaign]`` table.

    Attributes
    ----------
    runs : int
        Number of runs per variant when ``--runs`` is not given.
    seed : int
        Campaign seed when ``--seed`` is not given.
    randomise : tuple of (str, Distribution)
        Randomised initial conditions, sampled in this order with the run's generator.
    variants : tuple of (str, tuple of Override)
        Named override sets, applied after the randomised values (so a variant may pin one).
    histograms : tuple of str
        Metrics to plot; empty means the standard set of :mod:`chase.scenarios.campaigns.summary`.
    """

    runs: int = 100
    seed: int = 0
    randomise: tuple[tuple[str, Distribution], ...] = ()
    variants: tuple[tuple[str, tuple[Override, ...]], ...] = (("base", ()),)
    histograms: tuple[str, ...] = field(default=())

    def __post_init__(self) -> None:
        if isinstance(self.runs, bool) or not isinstance(self.runs, int) or self.runs < 1:
            raise ValueError(f"campaign.runs: must be an integer >= 1, got {self.runs!r}")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise ValueError(f"campaign.seed: must be an integer >= 0, got {self.seed!r}")
        if not self.variants:
            raise ValueError("campaign.variants: must name at least one variant")
        names = [name for name, _ in self.variants]
        if len(set(names)) != len(names) or any(not n for n in names):
            raise ValueError(f"campaign.variants: names must be distinct and non-empty, got {names}")

    @classmethod
    def from_table(cls, table: Mapping[str, Any] | None) -> CampaignSpec:
        """Validate a parsed ``[campaign]`` table (``None`` or ``{}``: one variant, nothing randomised)."""
        table = dict(table or {})
        unknown = sorted(set(table) - _CAMPAIGN_KEYS)
        if unknown:
            raise ValueError(f"campaign.{unknown[0]}: unknown key (allowed: {', '.join(sorted(_CAMPAIGN_KEYS))})")
        randomise = tuple(
            (key, _distribution(f"campaign.randomise.{key}", value))
            for key, value in _flatten("", _table("campaign.randomise", table.get("randomise", {})), _is_distribution)
        )
        variants_table = _table("campaign.variants", table.get("variants", {}))
        variants = tuple(
            (str(name), tuple(_flatten("", _table(f"campaign.variants.{name}", overrides), lambda _: False)))
            for name, overrides in variants_table.items()
        ) or (("base", ()),)
        histograms = table.get("histograms", [])
        if not isinstance(histograms, list) or not all(isinstance(h, str) for h in histograms):
            raise ValueError(f"campaign.histograms: must be a list of metric names, got {histograms!r}")
        return cls(runs=table.get("runs", 100), seed=table.get("seed", 0), randomise=randomise,
                   variants=variants, histograms=tuple(histograms))

    def variant_names(self) -> list[str]:
        return [name for name, _ in self.variants]

    def describe(self) -> dict[str, Any]:
        """JSON form identifying the campaign (stored so ``--resume`` can refuse a changed one)."""
        return {
            "randomise": [[key, dist.describe()] for key, dist in self.randomise],
            "variants": [[name, [list(o) for o in overrides]] for name, overrides in self.variants],
        }


def _table(path: str, value: Any) -> Mapping[str, Any]:
    if not isinstance(value, Mapping):
        raise ValueError(f"{path}: must be a table, got {value!r}")
    return value


def run_seed_sequences(campaign_seed: int, runs: int) -> list[np.random.SeedSequence]:
    """``SeedSequence(campaign_seed).spawn(runs)``: child ``i`` depends only on the seed and ``i``."""
    return np.random.SeedSequence(campaign_seed).spawn(runs)


def run_seed(sequence: np.random.SeedSequence) -> int:
    """The integer seed handed to the closed loop (``chase run --seed``), 63 bits."""
    return int(sequence.generate_state(1, np.uint64)[0] >> np.uint64(64 - _SEED_BITS))


def sample_overrides(spec: CampaignSpec, sequence: np.random.SeedSequence) -> tuple[Override, ...]:
    """The run's randomised initial conditions, drawn in declaration order.

    The generator is built from the run's own spawned sequence, a stream independent of the one
    the closed loop derives from :func:`run_seed`.
    """
    rng = np.random.default_rng(sequence)
    return tuple((key, dist.sample(rng)) for key, dist in spec.randomise)
