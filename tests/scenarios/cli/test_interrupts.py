"""Ctrl-C and SIGTERM are interrupts: the command stops within a solve, writes nothing, commits no interrupted run.

Real processes, real signals, real IPOPT solves (a signal that lands inside a CasADi solve is the hard case:
CasADi turns it into a failed solve). Each test waits for the closed loop to have started (its INFO line)
or for runs to be committed before it signals, so it exercises the loop and not the imports.
"""
from __future__ import annotations

import json
import os
import signal
import sqlite3
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
import tomllib

from chase.scenarios.cli.main import main
from chase.scenarios.config.toml_writer import dumps
from chase.solvers.interrupts import Interrupted, origin
from tests.support import ROOT
from tests.support.doubles import FINISHED_AFTER_SIGNAL, SLOW_SOLVES, register

STARTED = "closed loop:"


def _chase(*argv: str, cwd: Path) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "chase", "-v", *argv], cwd=cwd, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, start_new_session=True)


def _wait_for_line(proc: subprocess.Popen, text: str, timeout: float = 120.0) -> list[str]:
    lines, deadline = [], time.monotonic() + timeout
    while time.monotonic() < deadline:
        line = proc.stderr.readline()
        if not line:
            break
        lines.append(line)
        if text in line:
            return lines
    proc.kill()
    pytest.fail(f"{text!r} never appeared: {''.join(lines)[-2000:]}")


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_an_interrupted_run_stops_at_once_and_writes_nothing(tmp_path, sig):
    proc = _chase("run", "ch5-evasive", "--out", "run", cwd=tmp_path)  # 60 s of IPOPT-solved updates
    _wait_for_line(proc, STARTED)
    time.sleep(1.0)  # inside the loop, most of the time inside a solve
    sent = time.monotonic()
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 128 + sig, err[-2000:]
    assert time.monotonic() - sent < 5.0  # one solve, not the rest of the run
    # one line: no KeyboardInterruptException warning of CasADi's before it (the solve was let finish)
    assert err.strip().splitlines() == [f"chase: interrupted ({sig.name}); no output written"], err[-2000:]
    assert list(tmp_path.iterdir()) == []  # no folder, no hidden temporary one


def test_a_signal_after_the_output_is_written_does_not_kill_the_finished_command(tmp_path):
    """Sent as the last line appears, the signal lands while Python shuts down: the exit is the command's own."""
    codes = []
    for k in range(3):
        proc = subprocess.Popen([sys.executable, "-m", "chase", "run", "demo-pursuit", "--quick", "--set",
                                 "duration=0.5", "--out", f"run{k}"], cwd=tmp_path, stdout=subprocess.PIPE,
                                stderr=subprocess.PIPE, text=True)
        for line in proc.stdout:
            if line.startswith("wrote "):
                break
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=60)
        assert "Traceback" not in err, err
        codes.append(proc.returncode)
    assert set(codes) <= {0, 130}, codes  # not -2: killed by the default handler Python restores at exit
    assert all((tmp_path / f"run{k}" / "metrics.json").is_file() for k in range(3))


def test_a_ctrl_c_that_casadi_swallows_still_stops_the_run(tmp_path, monkeypatch, capsys):
    """The signal lands inside an IPOPT solve: CasADi ends that solve and returns a failure; the run still stops."""
    register(monkeypatch)
    SLOW_SOLVES.clear()
    out = tmp_path / "run"
    signalled = []

    def ctrl_c():
        signalled.append(time.monotonic())
        os.kill(os.getpid(), signal.SIGINT)

    timer = threading.Timer(1.0, ctrl_c)  # during the first solve, about 2 s of IPOPT iterations
    timer.start()
    try:
        code = main(["run", "demo-pursuit", "--out", str(out), "--set", "duration=2.0",
                     "--set", "uav.controller={type = 'slow_ipopt'}"])
    finally:
        timer.cancel()
    assert code == 130 and signalled
    # The rest of the solve it lands in (or, on a slow host, the one it lands just before) and no more, not the
    # 20 solves of the run: counted, since a loaded host stretches each 2 s solve.
    assert len([t for t in SLOW_SOLVES if t > signalled[0]]) <= 1
    assert "interrupted (SIGINT)" in capsys.readouterr().err
    assert not out.exists() and list(tmp_path.iterdir()) == []


def test_a_ctrl_c_inside_a_behaviour_waits_for_the_end_of_the_sample(tmp_path, monkeypatch, capsys):
    """The signal lands in the middle of a target's command (as it may inside a plant's CasADi call, where a raise
    came back as CasADi's SystemError and exit 1): the command finishes, the run stops at the next sample."""
    register(monkeypatch)
    FINISHED_AFTER_SIGNAL.clear()
    out = tmp_path / "run"
    code = main(["run", "demo-pursuit", "--out", str(out), "--set", "duration=2.0",
                 "--set", "target.behaviour={type = 'self_interrupting'}"])
    assert code == 130 and FINISHED_AFTER_SIGNAL == [0.5]
    assert "interrupted (SIGINT)" in capsys.readouterr().err and not out.exists()


def test_an_interrupt_that_a_library_wrapped_is_still_an_interrupt():
    try:
        try:
            raise Interrupted(signal.SIGINT)
        except Interrupted as stop:
            raise SystemError("<function DM.__array__> returned a result with an exception set") from stop
    except SystemError as wrapped:
        assert origin(wrapped) is wrapped.__cause__
    assert origin(ValueError("x")) is None


RUNS = 8  # of the interrupted campaign: two variants


def _campaign_file(folder: Path) -> Path:
    """ch5-evasive shortened to 15 s runs, four of each of its two variants.

    Long enough that 0.7 s after the second committed run most are still to come: with the SQP tracker a 5 s run
    took 0.2 s, and two workers finished all six before the signal.
    """
    table = tomllib.loads((ROOT / "scenarios" / "data" / "ch5-evasive.toml").read_text())
    table.update(name="short-evasive", duration=15.0)
    table["campaign"]["runs"] = RUNS // 2
    path = folder / "short-evasive.toml"
    path.write_text(dumps(table))
    return path


def _rows(db: Path) -> dict[tuple[str, int], tuple]:
    with sqlite3.connect(db) as con:
        rows = con.execute("SELECT variant, run_index, seed, status, error, overrides, metrics FROM runs").fetchall()
    out = {}
    for variant, index, seed, status, error, overrides, metrics in rows:
        values = {k: v for k, v in json.loads(metrics).items() if "solve_time" not in k}  # CPU times vary
        out[(variant, index)] = (seed, status, error, overrides, values)
    return out


@pytest.fixture(scope="module")
def reference(tmp_path_factory) -> dict[tuple[str, int], tuple]:
    """The same campaign, uninterrupted."""
    folder = tmp_path_factory.mktemp("reference")
    path = _campaign_file(folder)
    done = subprocess.run([sys.executable, "-m", "chase", "mc", str(path), "--workers", "2", "--out", "mc"],
                          cwd=folder, capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    rows = _rows(folder / "mc" / "runs.sqlite")
    assert len(rows) == RUNS and all(r[1] == "ok" for r in rows.values())
    return rows


@pytest.mark.parametrize("workers", [1, 2])
def test_an_interrupted_campaign_commits_no_interrupted_run_and_resumes_equal(tmp_path, reference, workers):
    path = _campaign_file(tmp_path)
    db = tmp_path / "mc" / "runs.sqlite"
    proc = _chase("mc", str(path), "--workers", str(workers), "--out", "mc", cwd=tmp_path)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and proc.poll() is None:
        time.sleep(0.05)
        try:
            if db.exists() and len(_rows(db)) >= 2:
                break
        except sqlite3.OperationalError:  # the schema not written yet
            pass
    assert proc.poll() is None, "the campaign ended before it could be interrupted"
    time.sleep(0.7)  # land inside a run, most likely inside a solve
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert "interrupted (SIGINT)" in err.strip().splitlines()[-1]
    committed = _rows(db)
    assert 2 <= len(committed) < RUNS
    for key, row in committed.items():  # every committed run is the uninterrupted campaign's run
        assert row == reference[key], key
    if workers > 1:
        time.sleep(1.0)
        group = subprocess.run(["ps", "-o", "pid=,stat=,args=", "-g", str(proc.pid)], capture_output=True,
                               text=True).stdout.splitlines()
        alive = [row for row in group if row.split()[1][0] != "Z"]  # a zombie is dead (this sandbox's init
        assert alive == [], f"a process outlived the interrupted campaign: {alive}"  # may be slow to reap)
    resumed = subprocess.run([sys.executable, "-m", "chase", "mc", str(path), "--workers", str(workers),
                              "--out", "mc", "--resume"], cwd=tmp_path, capture_output=True, text=True,
                             env={**os.environ})
    assert resumed.returncode == 0, resumed.stderr
    assert _rows(db) == reference


def _alive(group: int) -> list[str]:
    rows = subprocess.run(["ps", "-o", "pid=,stat=,ppid=,args=", "-g", str(group)], capture_output=True,
                          text=True).stdout.splitlines()
    return [row for row in rows if row.split()[1][0] != "Z"]  # a zombie is dead, only not yet reaped


def test_the_workers_of_a_killed_campaign_end_with_it(tmp_path):
    """SIGKILL reaches the parent alone and no handler runs: its workers notice and end within seconds."""
    path = _campaign_file(tmp_path)
    db = tmp_path / "mc" / "runs.sqlite"
    proc = _chase("mc", str(path), "--workers", "2", "--out", "mc", cwd=tmp_path)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and proc.poll() is None and len(_alive(proc.pid)) < 3:
        time.sleep(0.1)  # the parent and its two workers
    assert proc.poll() is None and len(_alive(proc.pid)) >= 3, "the workers never started"
    proc.kill()
    proc.wait(timeout=10)
    deadline = time.monotonic() + 5.0
    while time.monotonic() < deadline and _alive(proc.pid):
        time.sleep(0.1)
    assert _alive(proc.pid) == [], "a worker outlived its killed parent by 5 s"
    assert not db.exists() or all(r[1] == "ok" for r in _rows(db).values())
