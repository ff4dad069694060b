"""Progress bars: ``--progress`` draws one on stderr even off a terminal, ``--quiet`` and the default off one none.

The bar is tqdm's own text, so its presence is read from stderr (``NN%|`` and the simulated seconds); the
engine's callback is checked against the run it reports on: one call per plant step, ending at the last
sample's time.
"""
from __future__ import annotations

import re
import subprocess
import sys
import warnings

import pytest

from chase.scenarios.campaigns.compare import compare
from chase.scenarios.cli.main import build_parser, main
from chase.scenarios.config.build import build_loop
from chase.scenarios.config.scenario import load_scenario
from chase.scenarios.sim.progress import TimeBar

DEMO = "demo-pursuit"
SHORT = ["--quick", "--set", "duration=2"]  # 2 s of the demo: 20 solves, a bar all the same
BAR = re.compile(r"run demo-pursuit:\s+100%\|.*\| 2\.0/2\.0 s simulated")


def _run(tmp_path, *flags: str) -> subprocess.CompletedProcess:
    """``chase run`` in a child process whose stderr is a pipe, not a terminal."""
    return subprocess.run([sys.executable, "-m", "chase", "run", DEMO, *SHORT, "--out", str(tmp_path / "o"), *flags],
                          capture_output=True, text=True, timeout=300, check=False)


def test_progress_draws_a_bar_off_a_terminal_and_quiet_or_the_default_none(tmp_path):
    shown = _run(tmp_path, "--progress")
    assert shown.returncode == 0, shown.stderr
    assert BAR.search(shown.stderr), shown.stderr
    assert "%|" not in shown.stdout  # the bar is on stderr only: stdout stays the summary
    assert "Warning" not in shown.stderr
    for flags in (("--quiet",), ()):
        quiet = _run(tmp_path, *flags)
        assert quiet.returncode == 0, quiet.stderr
        assert "%|" not in quiet.stderr and "simulated" not in quiet.stderr, (flags, quiet.stderr)


@pytest.mark.parametrize("argv", [["run", DEMO], ["compare", DEMO, "--controllers", "opti,sampling"],
                                  ["mc", DEMO], ["report"]])
def test_every_waiting_command_takes_progress_and_quiet_but_not_both(argv, capsys):
    parser = build_parser()
    assert parser.parse_args([*argv, "--progress"]).progress is True
    assert parser.parse_args([*argv, "--quiet"]).progress is False
    assert parser.parse_args(argv).progress is None  # main() decides: whether stderr is a terminal
    with pytest.raises(SystemExit) as exc:
        parser.parse_args([*argv, "--progress", "--quiet"])
    assert exc.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "not allowed with argument" in err[0]


def test_the_default_is_no_bar_when_stderr_is_not_a_terminal(tmp_path, capsys):
    assert main(["run", DEMO, *SHORT, "--out", str(tmp_path / "o")]) == 0  # capsys: stderr is no terminal
    assert "simulated" not in capsys.readouterr().err


def test_the_engine_reports_every_step_up_to_the_last_sample():
    scenario = load_scenario(DEMO, ["duration=2"])
    calls: list[tuple[float, float]] = []
    result = build_loop(scenario).run(lambda t, duration: calls.append((t, duration)))
    assert len(calls) == len(result.t) - 1  # once per plant step
    assert [t for t, _ in calls] == pytest.approx(list(result.t[1:]))
    assert [d for _, d in calls] == pytest.approx([2.0] * len(calls))


@pytest.mark.parametrize(("scenario", "names", "loops"), [
    ("ch3-zigzag", ("opti", "sampling"), 3),  # two backends: a run of each and the shadowed run
    (DEMO, ("pn", "pure_pursuit"), 2),  # two controller types: a run of each
])
def test_a_comparison_reports_one_clock_over_all_its_loops(scenario, names, loops):
    calls: list[tuple[float, float]] = []
    compare(scenario, names, runs=1, overrides=("duration=1",), progress=lambda t, d: calls.append((t, d)))
    times = [t for t, _ in calls]
    assert [d for _, d in calls] == pytest.approx([loops * 1.0] * len(calls))
    assert times[-1] == pytest.approx(loops * 1.0)
    assert all(b > a for a, b in zip(times, times[1:]))  # one clock, never going back


def test_a_bar_past_its_end_by_rounding_stays_at_its_end(capsys):
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # tqdm warns when its count passes its total
        with TimeBar("run x") as bar:
            bar(1.0, 2.0)
            bar(2.0 + 1e-12, 2.0)  # 40 steps of 0.05 s summed in floats
    assert "100%|" in capsys.readouterr().err
