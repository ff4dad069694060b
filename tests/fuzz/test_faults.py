"""Fault tests: SIGINT, SIGTERM and SIGKILL at seeded random moments to `chase run` and `chase mc` (1, 2 workers).

A moment is drawn between the process start (imports included) and the end of an uninterrupted run of the same
command, so a signal lands in the imports, the closed loop, an IPOPT solve, a commit or the final writing. After
it: the exit status is the signal's (130, 143, or killed), or 0 when the command had already finished; stderr holds
no traceback; no process of the command's group is alive 5 s later; nothing was written beside ``--out`` and the
user's file is untouched. A ``chase run`` leaves no folder; a campaign's store passes SQLite's integrity check,
holds no duplicate, and every committed row equals the uninterrupted campaign's, and ``--resume`` completes it
equal to that campaign (metrics without CPU times). The default form signals a few times; the slow form does the
issue's acceptance, 20 SIGINTs into a serial and into a parallel campaign, and more SIGTERMs and SIGKILLs.
"""
from __future__ import annotations

import json
import os
import random
import signal
import sqlite3
import subprocess
import sys
import time
from collections import Counter
from pathlib import Path

import pytest
import tomllib

from chase.scenarios.config.toml_writer import dumps
from tests.fuzz.harness import COUNTS, PRECIOUS, SENTINEL
from tests.support import ROOT

SEED = 20261220
RUNS = 3
"""Runs per variant of the campaign (two variants): six runs of 2 s of ch5-evasive, IPOPT solves every 0.1 s."""


def _folder(parent: Path, name: str, runs: int = RUNS) -> Path:
    folder = parent / name
    folder.mkdir()
    (folder / SENTINEL).write_bytes(PRECIOUS)
    table = tomllib.loads((ROOT / "scenarios" / "data" / "ch5-evasive.toml").read_text())
    table.update(name="fault-evasive", duration=2.0)
    table["campaign"]["runs"] = runs
    (folder / "s.toml").write_text(dumps(table))
    return folder


def _start(argv: list[str], cwd: Path) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "chase", *argv], cwd=cwd, stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, text=True, start_new_session=True)


def _alive(group: int) -> list[str]:
    rows = subprocess.run(["ps", "-o", "pid=,stat=,args=", "-g", str(group)], capture_output=True,
                          text=True).stdout.splitlines()
    return [row for row in rows if row.split()[1][0] != "Z"]  # a zombie is dead, only not yet reaped


def _rows(db: Path) -> dict[tuple[str, int], tuple]:
    with sqlite3.connect(db) as con:
        assert con.execute("PRAGMA integrity_check").fetchone()[0] == "ok"
        rows = con.execute("SELECT variant, run_index, seed, status, error, overrides, metrics FROM runs").fetchall()
    keys = [(v, i) for v, i, *_ in rows]
    assert len(keys) == len(set(keys)), f"a run committed twice: {sorted(keys)}"
    out = {}
    for variant, index, seed, status, error, overrides, metrics in rows:
        values = {k: v for k, v in json.loads(metrics).items() if "solve_time" not in k}  # CPU times vary
        out[(variant, index)] = (seed, status, error, overrides, values)
    return out


def _mc(workers: int, resume: bool = True) -> list[str]:
    return ["mc", "s.toml", "--workers", str(workers), "--out", "mc", *(["--resume"] if resume else [])]


@pytest.fixture(scope="module")
def reference(tmp_path_factory) -> dict:
    """The uninterrupted campaign's rows."""
    folder = _folder(tmp_path_factory.mktemp("faults"), "reference")
    done = subprocess.run([sys.executable, "-m", "chase", *_mc(1, resume=False)], cwd=folder, capture_output=True,
                          text=True)
    assert done.returncode == 0, done.stderr
    rows = _rows(folder / "mc" / "runs.sqlite")
    assert len(rows) == 2 * RUNS
    return rows


def _signal_at(proc: subprocess.Popen, sig: signal.Signals, delay: float) -> tuple[int, str, bool]:
    """Send ``sig`` ``delay`` s after the start (unless finished); returns (status, stderr, whether it was sent)."""
    try:
        proc.wait(timeout=delay)
        sent = False
    except subprocess.TimeoutExpired:
        proc.send_signal(sig)
        sent = True
    _, err = proc.communicate(timeout=120)
    return proc.returncode, err, sent


def _record(what: str, sig: signal.Signals, code: int, sent: bool, detail: str = "") -> None:
    outcome = f"{sig.name} -> exit {code}" if sent else "finished before the signal"
    COUNTS.setdefault(f"faults {what}", Counter())[outcome + detail] += 1


def _committed(db: Path) -> int:
    try:
        with sqlite3.connect(db) as con:
            return con.execute("SELECT count(*) FROM runs").fetchone()[0]
    except sqlite3.Error:  # not there yet, or its schema not written yet
        return 0


def _signal_after_commits(proc: subprocess.Popen, sig: signal.Signals, db: Path, commits: int,
                          delay: float) -> tuple[int, str, bool]:
    """Send ``sig`` ``delay`` s after the campaign has committed ``commits`` runs (0: after its start)."""
    deadline = time.monotonic() + 300
    while commits and proc.poll() is None and time.monotonic() < deadline and _committed(db) < commits:
        time.sleep(0.05)
    return _signal_at(proc, sig, delay)


def _after(proc: subprocess.Popen, sig: signal.Signals, code: int, err: str, sent: bool, folder: Path,
           outputs: set[str]) -> None:
    """What every signalled command must leave behind."""
    if sent and code != 0:
        # SIGKILL cannot be handled; the others are interrupts (and ignored once the command has finished)
        assert code == (-sig if sig == signal.SIGKILL else 128 + sig), f"exit {code} after {sig.name}: {err[-2000:]}"
    else:
        assert code == 0, err[-2000:]
    if sig != signal.SIGKILL:
        assert "Traceback" not in err, err[-3000:]
    deadline = time.monotonic() + 5.0
    while time.monotonic() < deadline and _alive(proc.pid):
        time.sleep(0.1)
    assert _alive(proc.pid) == [], f"a process outlived the {sig.name}ed command by 5 s"
    assert (folder / SENTINEL).read_bytes() == PRECIOUS
    left = {p.name for p in folder.iterdir()} - {SENTINEL, "s.toml", *outputs}
    if sig == signal.SIGKILL:  # nothing can clean up after SIGKILL: the next write into the output removes these
        left = {name for name in left if not any(name.startswith(f".{o}.") and name.endswith(".tmp") for o in outputs)}
    assert not left, sorted(os.listdir(folder))


def check_run(folder: Path, sig: signal.Signals, delay: float) -> None:
    proc = _start(["run", "s.toml", "--out", "run"], folder)
    code, err, sent = _signal_at(proc, sig, delay)
    _after(proc, sig, code, err, sent, folder, {"run"})
    if code == -sig and sig != signal.SIGKILL:  # the run completed before Python finalised
        assert {"metrics.json", "log.npz", "scenario.toml"} <= {p.name for p in (folder / "run").iterdir()}
    elif code != 0:
        assert not (folder / "run").exists()
    if code == -signal.SIGKILL and any(folder.glob(".run.*.tmp")):
        again = subprocess.run([sys.executable, "-m", "chase", "run", "s.toml", "--out", "run", "--set",
                                "duration=0.2"], cwd=folder, capture_output=True, text=True)
        assert again.returncode == 0, again.stderr[-2000:]
        assert not any(folder.glob(".run.*.tmp")), "the killed run's temporary outlived the next run"
    _record("chase run", sig, code, sent)


def check_campaign(folder: Path, workers: int, sig: signal.Signals, rng: random.Random, reference: dict,
                   resume: bool = True) -> bool:
    """Signal one campaign at a random moment (0.3-4 s after its start, or up to 1 s after its k-th commit),
    check what it left, resume it if asked; True when it has all its runs."""
    db = folder / "mc" / "runs.sqlite"
    before = _committed(db)
    proc = _start(_mc(workers), folder)
    commits = rng.randrange(before, max(before + 1, len(reference) - 1))
    code, err, sent = _signal_after_commits(proc, sig, db, commits, rng.uniform(0.0, 1.0) if commits > before
                                            else rng.uniform(0.3, 4.0))
    _after(proc, sig, code, err, sent, folder, {"mc"})
    committed = _rows(db) if db.exists() else {}
    for key, row in committed.items():
        assert row == reference[key], f"run {key} committed after {sig.name} differs from the uninterrupted one"
    if code == 0 or code == -sig and sig != signal.SIGKILL:  # completed (see _after)
        assert committed == reference and (folder / "mc" / "summary.json").is_file()
    _record(f"chase mc --workers {workers}", sig, code, sent, f", {len(committed)} of {len(reference)} runs committed")
    if resume and (code != 0 or len(committed) < len(reference)):  # interrupted, perhaps while writing its files
        done = subprocess.run([sys.executable, "-m", "chase", *_mc(workers)], cwd=folder, capture_output=True,
                              text=True)
        assert done.returncode == 0, done.stderr[-2000:]
        committed = _rows(db)
        assert committed == reference
    return len(committed) == len(reference)


def _moments(rng: random.Random, span: float, n: int) -> list[float]:
    return [rng.uniform(0.2, span) for _ in range(n)]


def test_a_signalled_run_writes_nothing(tmp_path):
    """SIGINT at a random moment of `chase run` (imports, loop, solve or writing); SIGTERM and SIGKILL: slow."""
    check_run(_folder(tmp_path, "run"), signal.SIGINT, random.Random(SEED).uniform(0.2, 8.0))


@pytest.mark.parametrize("workers, sig", [(1, signal.SIGINT), (2, signal.SIGKILL)],
                         ids=["serial-SIGINT", "parallel-SIGKILL"])
def test_a_signalled_campaign_commits_only_finished_runs_and_resumes_equal(tmp_path, reference, workers, sig):
    check_campaign(_folder(tmp_path, "c"), workers, sig, random.Random(f"{SEED}-{workers}-{sig.name}"), reference)


@pytest.mark.slow
@pytest.mark.parametrize("workers", [1, 2], ids=["serial", "parallel"])
def test_twenty_sigints_into_a_campaign_change_no_committed_run(tmp_path_factory, workers):
    """The issue's acceptance: 20 SIGINTs at random moments, each followed by a `--resume` that is interrupted
    in turn; no committed run ever differs from the uninterrupted campaign's, which the last resume completes."""
    parent = tmp_path_factory.mktemp(f"twenty{workers}")
    runs = 10
    folder = _folder(parent, "reference", runs)
    done = subprocess.run([sys.executable, "-m", "chase", *_mc(workers, resume=False)], cwd=folder,
                          capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    reference = _rows(folder / "mc" / "runs.sqlite")
    rng = random.Random(f"{SEED}-twenty-{workers}")
    attempt, signalled = 0, 0
    folder = _folder(parent, f"c{attempt}", runs)
    while signalled < 20:
        complete = check_campaign(folder, workers, signal.SIGINT, rng, reference, resume=False)
        signalled += 1
        if complete:  # start another campaign
            attempt += 1
            folder = _folder(parent, f"c{attempt}", runs)
    if not complete:  # the last resume completes it
        done = subprocess.run([sys.executable, "-m", "chase", *_mc(workers)], cwd=folder, capture_output=True,
                              text=True)
        assert done.returncode == 0, done.stderr[-2000:]
        assert _rows(folder / "mc" / "runs.sqlite") == reference


@pytest.mark.slow
@pytest.mark.parametrize("workers", [1, 2], ids=["serial", "parallel"])
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM, signal.SIGKILL], ids=["SIGINT", "SIGTERM", "SIGKILL"])
def test_more_signals_at_random_moments(tmp_path, reference, workers, sig):
    rng = random.Random(f"{SEED}-more-{workers}-{sig.name}")
    for i in range(5):
        check_campaign(_folder(tmp_path, f"c{i}"), workers, sig, rng, reference)
    for i, delay in enumerate(_moments(rng, 8.0, 3)):
        check_run(_folder(tmp_path, f"r{i}"), sig, delay)
