"""Shared pytest fixtures: headless plotting and seeded randomness."""
from __future__ import annotations

import os

os.environ.setdefault("MPLBACKEND", "Agg")

import numpy as np
import pytest


@pytest.fixture
def rng() -> np.random.Generator:
    """A seeded generator; tests never touch the global ``np.random`` state."""
    return np.random.default_rng(20261212)
