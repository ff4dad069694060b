"""The fuzz suite's fixtures, and the count of generated cases each property tried (end of the session)."""
from __future__ import annotations

import pytest

from chase.scenarios.analysis import output
from tests.fuzz.harness import COUNTS


@pytest.fixture
def no_plots(monkeypatch: pytest.MonkeyPatch) -> None:
    """Runs write every file but the PNGs: matplotlib takes 2-3 s a run, the closed loop of a short case 0.1 s.

    The slow forms of the properties keep the plots.
    """
    monkeypatch.setattr(output, "save_plots", lambda *args, **kwargs: None)
    monkeypatch.setattr(output, "extra_plots", lambda *args, **kwargs: None)


def pytest_terminal_summary(terminalreporter) -> None:
    if not COUNTS:
        return
    terminalreporter.section("fuzz: generated cases tried")
    for prop, counts in sorted(COUNTS.items()):
        outcomes = ", ".join(f"{k}: {v}" for k, v in sorted(counts.items()))
        terminalreporter.write_line(f"{prop}: {sum(counts.values())} cases ({outcomes})")
