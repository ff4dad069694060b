"""Shared pytest fixtures: headless plotting, strict drivers and seeded randomness."""
from __future__ import annotations

import os

os.environ.setdefault("MPLBACKEND", "Agg")
# A controller's exception is a bug, not a failed solve: every driver of the suite re-raises it
# (the processes the suite starts inherit this), so a TypeError fails its test instead of being
# counted as a fallback. Tests of the fallback chain itself turn it off with the `lenient` fixture.
os.environ["CHASE_STRICT"] = "1"

import numpy as np
import pytest


@pytest.fixture
def rng() -> np.random.Generator:
    """A seeded generator; tests never touch the global ``np.random`` state."""
    return np.random.default_rng(20261212)


@pytest.fixture
def lenient(monkeypatch: pytest.MonkeyPatch) -> None:
    """Drivers count a controller's exception and fall back, as for users (the chain's own tests)."""
    monkeypatch.setenv("CHASE_STRICT", "0")
