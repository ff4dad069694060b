"""The table of the smart evader (``[target.behaviour]`` with ``type = "smart_evader"``).

Its behaviour solves CasADi problems; the table is validated apart from it, so that a scenario file is
checked without CasADi. (The other behaviours are plain numpy and keep their tables beside them.)
"""
from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Literal

from chase.models import _validate as val
from chase.solvers.params import EVADER_SAMPLING, SamplingParams


@dataclass(frozen=True)
class SmartEvaderParams:
    """Table ``[target.behaviour]`` with ``type = "smart_evader"``; the limits come from the target's model."""

    backend: Literal["opti", "sampling"] = "opti"
    dt: float = 2.0  # s, prediction interval of the two-step problem
    v_amax: float = 40.0  # m/s, UAV top speed the target assumes (3.22); 3.5.4: 40
    target_model: Literal["kim", "flee"] = "kim"
    n_sam: int = 1000  # sampling backend: interior samples (the thesis' n_sam)
    n_edge: int | None = None  # sampling backend: samples per edge or arc; None: n_sam // 10

    def __post_init__(self) -> None:
        val.positive("dt", self.dt)
        val.positive("v_amax", self.v_amax)
        self.sampling()

    def sampling(self) -> SamplingParams:
        """The sampling backend's settings: the evader's defaults (:data:`chase.solvers.params.EVADER_SAMPLING`,
        closed-form inner minimum and boundary polish) with this table's sample counts (validated)."""
        return replace(EVADER_SAMPLING, n_sam=self.n_sam, n_edge=self.n_edge)
