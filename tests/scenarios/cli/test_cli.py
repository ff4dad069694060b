"""The chase command line: list, run, the output folder contract and the error contract."""
from __future__ import annotations

import contextlib
import io
import json
import logging
import os
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
import tomllib

from chase.scenarios.analysis import output
from chase.scenarios.cli.main import main
from chase.scenarios.config.scenario import load_scenario, scenario_from_table
from chase.scenarios.config.toml_writer import dumps
from tests.scenarios.problems.test_solve_cli import MINMAX as MINMAX_INPUT
from tests.support import ROOT
from tests.support.doubles import register

DEMO = "demo-pursuit"
PNG = b"\x89PNG\r\n\x1a\n"


@dataclass(frozen=True)
class Completed:
    returncode: int
    stdout: str
    stderr: str


@pytest.fixture(scope="module")
def demo_run(tmp_path_factory):
    """One full `chase run demo-pursuit --out DIR` (about 3 s)."""
    out = tmp_path_factory.mktemp("run") / "demo"
    stdout, stderr = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(stdout), contextlib.redirect_stderr(stderr):
        code = main(["run", DEMO, "--out", str(out)])
    return Completed(code, stdout.getvalue(), stderr.getvalue()), out


def test_list_prints_names_then_descriptions(capsys):
    assert main(["list"]) == 0
    lines = capsys.readouterr().out.splitlines()
    demo = next(line for line in lines if line.split()[0] == DEMO)
    assert "PN pursuer" in demo


def test_console_script_is_installed():
    proc = subprocess.run([str(Path(sys.executable).with_name("chase")), "list"], capture_output=True, text=True)
    assert proc.returncode == 0 and DEMO in proc.stdout


def test_run_prints_a_summary_and_writes_every_output(demo_run):
    proc, out = demo_run
    assert proc.returncode == 0, proc.stderr
    assert "all_neutralised" in proc.stdout and "dist_min" in proc.stdout and "solver_failures" in proc.stdout
    assert {"metrics.json", "log.npz", "scenario.toml"} <= {p.name for p in out.iterdir()}
    assert not [p for p in out.parent.iterdir() if p.name.startswith(".")]  # no temporary left


def test_log_has_the_documented_keys_and_shapes(demo_run):
    _, out = demo_run
    with np.load(out / "log.npz", allow_pickle=False) as log:
        T = log["t"].shape[0]
        for key in ("uav_pos", "uav_vel", "uav_acc"):
            assert log[key].shape == (T, 1, 3)
        for key in ("target_pos", "target_vel"):
            assert log[key].shape == (T, 1, 3)
        for key in ("solve_time", "success"):
            assert log[key].shape == (T, 1)
        assert log["success"].dtype == bool and str(log["termination"]) == "all_neutralised"
        assert list(log["event_kind"]) == ["capture", "neutralised"]
        assert all(log[k].dtype != object for k in log.files)


def test_metrics_json_is_flat_and_strict(demo_run):
    _, out = demo_run
    metrics = json.loads((out / "metrics.json").read_text(), parse_constant=lambda c: pytest.fail(c))
    assert all(isinstance(v, (int, float, str)) for v in metrics.values())
    assert metrics["termination"] == "all_neutralised" and metrics["dist_min"] <= 2.0
    assert metrics["solver_failures"] == 0 and metrics["fallbacks"] == 0


def test_resolved_scenario_reloads_to_the_same_configuration(demo_run):
    _, out = demo_run
    assert load_scenario(out / "scenario.toml") == load_scenario(DEMO)


def test_plots_are_pngs(demo_run):
    _, out = demo_run
    pngs = sorted(p.name for p in out.glob("*.png"))
    assert {"distance.png", "solve_time.png", "states.png", "trajectories.png"} <= set(pngs)  # chapters add more
    for name in pngs:
        assert (out / name).read_bytes()[:8] == PNG


def test_help_explains_every_option(capsys):
    for argv in (["--help"], ["run", "--help"]):
        with pytest.raises(SystemExit) as info:
            main(argv)
        assert info.value.code == 0
    text = capsys.readouterr().out
    for option in ("list", "run", "--out", "--seed", "--quick", "--set", "NAME", "--verbose"):
        assert option in text


def _bad_file(tmp_path: Path) -> Path:
    path = tmp_path / "broken.toml"
    path.write_text("name = 'x'\nduration = [\n")
    return path


@pytest.mark.parametrize("argv, fragment", [
    (["run", "no-such-scenario"], "unknown scenario 'no-such-scenario'"),
    (["run", "missing/file.toml"], "cannot read missing/file.toml: No such file"),
    (["run", "BROKEN"], "not valid TOML"),
    (["run", DEMO, "--set", "uav.wingspan=3"], "uav.wingspan: unknown key"),
    (["run", DEMO, "--set", "sensing.typo.deep=3"], "sensing.typo: unknown key"),
    (["run", DEMO, "--set", "uav.r_min='big'"], "uav.r_min: must be a number, got str 'big'"),
    (["run", DEMO, "--set", "dt_sim=0"], "dt_sim: must be > 0, got 0"),
    (["run", DEMO, "--set", "dt_sim=-1"], "dt_sim: must be > 0, got -1"),
    (["run", DEMO, "--set", "uav.v_min=25"], "uav.v_min: must be <= v_max (20), got 25"),
    (["run", DEMO, "--set", "uav.r_min=-3"], "uav.r_min: must be > 0, got -3"),
    (["run", DEMO, "--set", "noequals"], "--set noequals: expected dotted.key=value"),
    (["run", DEMO, "--set", "uav.pos=[1,"], "is not a TOML value"),
    (["run", DEMO, "--seed", "x"], "argument --seed: invalid int value"),
    (["run"], "the following arguments are required: NAME"),
    (["fly"], "invalid choice: 'fly'"),
    # Checks that check every axis and every value, before anything runs or is allocated.
    (["run", DEMO, "--set", "uav.pos=[0, 0, 99999]"], "uav.pos: [0.0, 0.0, 99999.0] lies outside the arena"),
    (["run", DEMO, "--set", "uav.vel=[nan, 0, 0]"], "uav.vel[0]: must be a finite number, got nan"),
    (["run", DEMO, "--set", "uav.vel=[1e308, 0, 0]"], "uav.vel: speed 1e+308 m/s exceeds 2 v_max = 40 m/s"),
    (["run", DEMO, "--set", "uav.vel=[41, 0, 0]"], "uav.vel: speed 41 m/s exceeds 2 v_max = 40 m/s"),
    (["run", DEMO, "--set", "target.vel=[20, 20, 0]"], "target.vel: horizontal speed 28.2843 m/s exceeds 2 v_gmax"),
    (["run", DEMO, "--set", "duration=1" + "0" * 400], "duration: must be a finite number, got an integer of 401"),
    (["run", DEMO, "--set", "seed=1" + "0" * 400], "seed: must be an integer of magnitude below 2**63"),
    (["run", DEMO, "--set", "duration=1e308"], "duration: 1e+308 s at dt_sim = 0.02 s is inf plant steps"),
    (["run", DEMO, "--set", "duration=2e5"], "(2e+07 agent-steps), over max_steps = 2e+06; shorten the run or raise"),
    (["run", DEMO, "--set", "dt_sim=1e-300"], "over max_steps"),
    (["run", "ch5-helix", "--set", "target.inner_dt=1e-9"], "target[0].inner_dt: 1e-09 s is 1e+08 inner steps per"),
    (["run", DEMO, "--set", "uav.driver.reference='cooperative'"], "the cooperative controller needs a [team] table"),
    (["run", DEMO, "--set", "sensing.position_noise=1e308"], "sensing.position_noise: must be in [0, 1e+06]"),
    (["run", "DEEP"], "arrays or tables nested too deeply"),
    (["run", "/dev/zero"], "/dev/zero: not a regular file"),
    (["report", "--quick", "--only", "no-such", "--out", "rep"], "--only: unknown scenario 'no-such'"),
])
def test_bad_input_exits_2_with_one_line_and_writes_nothing(tmp_path, capsys, monkeypatch, argv, fragment):
    monkeypatch.chdir(tmp_path)
    deep = tmp_path / "deep.toml"
    deep.write_text("x = " + "[" * 5000 + "]" * 5000 + "\n")
    argv = [str(_bad_file(tmp_path)) if a == "BROKEN" else str(deep) if a == "DEEP" else a for a in argv]
    before = set(tmp_path.iterdir())
    try:
        code = main([*argv, "--out", str(tmp_path / "out")] if argv[0] == "run" and len(argv) > 1 else argv)
    except SystemExit as exc:  # argparse's own usage errors
        code = exc.code
    err = capsys.readouterr().err
    assert code == 2
    assert len(err.strip().splitlines()) == 1 and fragment in err, err
    assert "Traceback" not in err
    assert set(tmp_path.iterdir()) == before  # no output folder, no temporary


def test_out_that_is_not_a_run_is_refused_untouched(tmp_path, capsys):
    foreign = tmp_path / "thesis"
    foreign.mkdir()
    (foreign / "chapter.tex").write_text("precious")
    assert main(["run", DEMO, "--quick", "--out", str(foreign)]) == 2
    assert "was not written by chase" in capsys.readouterr().err
    assert [p.name for p in foreign.iterdir()] == ["chapter.tex"]


def test_a_folder_that_merely_looks_like_a_run_is_refused_untouched(tmp_path, capsys):
    """The names of a run's files are not chase's signature: its manifest is."""
    look = tmp_path / "look"
    (look / "papers").mkdir(parents=True)
    for name in ("metrics.json", "log.npz", "scenario.toml"):
        (look / name).write_text("")
    (look / "thesis.tex").write_text("precious")
    (look / "papers" / "draft.pdf").write_text("precious")
    before = sorted(p.relative_to(look).as_posix() for p in look.rglob("*"))
    assert main(["run", DEMO, "--quick", "--out", str(look)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("chase: error: --out") and len(err.splitlines()) == 1
    assert sorted(p.relative_to(look).as_posix() for p in look.rglob("*")) == before
    assert (look / "thesis.tex").read_text() == "precious"


def test_a_users_file_beside_a_previous_run_stops_the_replacement(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["run", DEMO, "--quick", "--out", str(out), "--set", "duration=2"]) == 0
    (out / "notes.txt").write_text("mine")
    (out / "figures").mkdir()
    assert main(["run", DEMO, "--quick", "--out", str(out), "--set", "duration=3"]) == 2
    assert "'figures', which chase did not write" in capsys.readouterr().err
    assert (out / "notes.txt").read_text() == "mine"
    assert json.loads((out / "metrics.json").read_text())["duration"] == pytest.approx(2.0)  # the old run stays


def test_a_scenario_name_cannot_leave_the_output_folder(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    table = tomllib.loads((ROOT / "scenarios" / "data" / f"{DEMO}.toml").read_text())
    for evil in ("../../x", "/tmp/x", "a/b", "..", ".hidden", "x" * 65, "with space"):
        path = tmp_path / "evil.toml"
        path.write_text(dumps({**table, "name": evil}))
        assert main(["run", str(path), "--quick"]) == 2
        assert capsys.readouterr().err.startswith("chase: error: name:")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["evil.toml"]


def test_a_previous_run_is_replaced(tmp_path):
    out = tmp_path / "run"
    assert main(["run", DEMO, "--quick", "--out", str(out), "--set", "duration=2"]) == 0
    assert main(["run", DEMO, "--quick", "--out", str(out), "--set", "duration=3"]) == 0
    assert json.loads((out / "metrics.json").read_text())["duration"] == pytest.approx(3.0)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run"]


def test_failing_controller_run_counts_failures_and_fallbacks(tmp_path, monkeypatch, caplog, lenient):
    register(monkeypatch)
    out = tmp_path / "flaky"
    argv = ["run", DEMO, "--quick", "--out", str(out), "--set",
            "uav.controller={type = 'flaky', fail_every = 5, mode = 'raise'}", "--set", "uav.driver.reference=pn"]
    assert main(argv) == 0
    metrics = json.loads((out / "metrics.json").read_text())
    solves = metrics["solver_solves"]
    assert solves == 200  # 20 s at 0.1 s
    assert metrics["solver_failures"] == metrics["failures_exceptions"] == solves // 5
    assert metrics["fallback_reference"] == metrics["fallbacks"] == solves // 5
    with np.load(out / "log.npz", allow_pickle=False) as log:
        assert (~log["success"][log["control_update"]]).sum() == solves // 5
    warnings = [r for r in caplog.records if r.levelno == logging.WARNING and "scripted failure" in r.message]
    assert len(warnings) == 1  # the first exception is a warning, the rest are counted


def test_nan_state_exits_1_naming_agent_and_step(tmp_path, monkeypatch, capsys):
    register(monkeypatch)
    out = tmp_path / "nan"
    code = main(["run", DEMO, "--out", str(out), "--set", "target.behaviour={type = 'diverging', after = 0.5}"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 1 and len(err) == 1
    assert "target[0] 'car': non-finite state after step 25" in err[0]
    assert not out.exists()


def test_interrupted_run_leaves_no_folder(tmp_path, monkeypatch, capsys):
    register(monkeypatch)
    out = tmp_path / "stopped"
    code = main(["run", DEMO, "--out", str(out), "--set", "uav.controller={type = 'flaky', fail_every = 40, "
                 "mode = 'interrupt'}"])
    assert code == 130 and "interrupted" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []


def test_interrupt_while_writing_removes_the_partial_folder(tmp_path, monkeypatch):
    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(output, "save_plots", interrupted)
    out = tmp_path / "half"
    assert main(["run", DEMO, "--quick", "--out", str(out)]) == 130
    assert list(tmp_path.iterdir()) == []


def test_user_code_is_never_executed(tmp_path, capsys):
    marker = tmp_path / "pwned"
    for value in (f"__import__('pathlib').Path('{marker}').touch()", f"!!python/object:os.system '{marker}'"):
        assert main(["run", DEMO, "--quick", "--out", str(tmp_path / "o"), "--set", f"name={value}"]) == 2
    assert not marker.exists()
    capsys.readouterr()


def test_name_may_be_a_path(tmp_path, capsys):
    table = tomllib.loads((ROOT / "scenarios" / "data" / f"{DEMO}.toml").read_text())
    table["name"] = "copy"
    scenario_from_table(table)  # still valid
    path = tmp_path / "copy.toml"
    path.write_text((ROOT / "scenarios" / "data" / f"{DEMO}.toml").read_text()
                    .replace('name = "demo-pursuit"', 'name = "copy"'))
    assert main(["run", str(path), "--quick", "--out", str(tmp_path / "o")]) == 0
    assert "copy: duration" in capsys.readouterr().out


@pytest.mark.parametrize("argv", [
    ["run", DEMO, "--set", "uav.r_min='" + "x" * 5000 + "'"],
    ["run", DEMO, "--set", "uav." + "k" * 5000 + "=1"],
    ["run", "n" * 5000],
    ["fly" * 2000],
])
def test_an_error_line_shows_a_huge_value_by_its_ends(tmp_path, capsys, monkeypatch, argv):
    monkeypatch.chdir(tmp_path)
    try:
        code = main(argv)
    except SystemExit as exc:
        code = exc.code
    err = capsys.readouterr().err
    assert code == 2 and len(err.splitlines()) == 1
    assert len(err) < 400 and "characters) \u2026" in err, err
    assert list(tmp_path.iterdir()) == []


@pytest.mark.skipif(not Path("/proc/self").is_dir(), reason="needs a /proc file system")
@pytest.mark.parametrize("argv", [["run", DEMO, "--out", "/proc/chase-out"],
                                  ["solve", "minmax", "--input", "IN", "--plot", "/proc/chase.png"]])
def test_an_output_place_nothing_can_be_created_in_is_refused_before_the_work(tmp_path, capsys, argv):
    """/proc refuses new files to root too, for whom os.access says yes: the check must try."""
    (tmp_path / "in.json").write_text(json.dumps(MINMAX_INPUT))
    argv = [str(tmp_path / "in.json") if a == "IN" else a for a in argv]
    assert main(argv) == 2
    out, err = capsys.readouterr()
    assert out == "" and len(err.splitlines()) == 1 and "cannot write into /proc" in err, err


def test_the_next_run_removes_the_temporary_a_killed_run_left(tmp_path):
    """SIGKILL cannot be handled: the killed run's hidden folder stays until the next write into the same --out,
    which removes it because the process that owned it is gone; a live writer's and a foreign one stay."""
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True)
    left = {name: tmp_path / f".run.{name}.tmp" for name in ("dead", "live", "foreign")}
    for folder in left.values():
        folder.mkdir()
        (folder / "log.npz").write_bytes(b"partial")
    (left["dead"] / output.OWNER).write_text(dead.stdout)
    (left["live"] / output.OWNER).write_text(f"{os.getpid()}\n")
    assert main(["run", DEMO, "--quick", "--set", "duration=0.5", "--out", str(tmp_path / "run")]) == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == [".run.foreign.tmp", ".run.live.tmp", "run"]
    assert output.OWNER not in {p.name for p in (tmp_path / "run").iterdir()}
