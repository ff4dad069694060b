"""Campaigns on Dask: any scheduler address, a real scheduler and workers, a worker killed, Dask missing.

Every cluster here is real and on 127.0.0.1 (``tests.support.dask_cluster``: ``dask scheduler`` and
``dask worker`` processes on free ports); the addresses of other hosts are checked by the parser
alone, no test connects to them. A Dask campaign must store exactly the rows a ``--workers 1``
run of this machine stores (the wall time aside), each run once.
"""
from __future__ import annotations

import os
import shutil
import signal
import socket
import subprocess
import sys
from pathlib import Path

import pytest

from chase.scenarios.campaigns.executors import check_scheduler_address
from chase.scenarios.campaigns.runner import run_campaign
from chase.scenarios.config.campaign import CampaignSpec
from tests.support.campaign_standin import CAMPAIGN_TABLE
from tests.support.campaign_standin import run as standin
from tests.support.campaign_store import rows, wait_for_rows, without_timings
from tests.support.dask_cluster import dask_cluster, stop


def _chase(*argv: str, cwd: Path, timeout: float = 600) -> subprocess.CompletedProcess:
    """``chase ARGV`` as a user runs it: its own process, its own stderr."""
    return subprocess.run([sys.executable, "-m", "chase", *argv], cwd=cwd, capture_output=True, text=True,
                          timeout=timeout)


def _keys(stored: list[tuple]) -> list[tuple[str, int]]:
    return [(r[0], r[1]) for r in stored]


# --- the address check, on the parser alone ---------------------------------------------------


@pytest.mark.parametrize("address, normalised", [
    ("tls://scheduler.example.org:8786", "tls://scheduler.example.org:8786"),
    ("tcp://192.0.2.1:8786", "tcp://192.0.2.1:8786"),
    ("192.0.2.1:8786", "tcp://192.0.2.1:8786"),  # Dask's default scheme
    ("tcp://node-07.cluster.local:8786", "tcp://node-07.cluster.local:8786"),
    ("tcp://[2001:db8::1]:8786", "tcp://[2001:db8::1]:8786"),
    ("tcp://127.0.0.1:8786", "tcp://127.0.0.1:8786"),
    ("ucx://10.0.0.5:13337", "ucx://10.0.0.5:13337"),
    ("ws://10.0.0.5:8786", "ws://10.0.0.5:8786"),
])
def test_scheduler_addresses_of_any_host_are_accepted(address, normalised):
    assert check_scheduler_address(address) == normalised


@pytest.mark.parametrize("address, reason", [
    ("tcp://:8786", "no host"),
    ("foo://x:1", "unknown scheme 'foo'"),
    ("inproc://x:1", "unknown scheme 'inproc'"),  # in-process only: no worker could reach it
    ("tcp://host:notaport", "no port"),
    ("tcp://scheduler.example.org", "no port"),
    ("tcp://host:0", "no port"),
    ("tcp://host:65536", "no port"),
    ("tcp://host:8786/path", "nothing may follow the port"),
    ("tcp://bad_host!:8786", "bad host"),
    ("", "no host"),
])
def test_malformed_scheduler_addresses_are_refused_naming_the_option(address, reason):
    with pytest.raises(ValueError, match=r"^--scheduler: must be SCHEME://HOST:PORT with SCHEME one of tcp, tls, "
                                         r"ws, wss, ucx; (.*)" + reason) as info:
        check_scheduler_address(address)
    assert "\n" not in str(info.value)


# --- without distributed ----------------------------------------------------------------------

# The real command line, in a Python where `import distributed` fails as it does when it is not installed.
WITHOUT_DISTRIBUTED = ("import sys; sys.modules['distributed'] = None; from chase.cli import main; "
                       "sys.exit(main())")


# With a scheduler of another host: the check comes before any connection is tried.
@pytest.mark.parametrize("where", [pytest.param([], marks=pytest.mark.slow), ["--scheduler", "tcp://192.0.2.1:8786"]])
def test_dask_without_distributed_is_one_line_exit_2_and_writes_nothing(tmp_path, where):
    out = tmp_path / "mc"
    proc = subprocess.run([sys.executable, "-c", WITHOUT_DISTRIBUTED, "mc", "demo-pursuit", "--runs", "1",
                           "--quick", "--executor", "dask", *where, "--out", str(out)],
                          cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2, proc.stderr
    assert proc.stderr.startswith("chase: error: --executor dask: needs the distributed package, install the "
                                  "[dist] extra (pip install 'chase-uav[dist]')")
    assert len(proc.stderr.strip().splitlines()) == 1 and proc.stdout == ""
    assert not out.exists() and sorted(p.name for p in tmp_path.iterdir()) == []


# --- Dask's logging follows -v ----------------------------------------------------------------


@pytest.mark.parametrize("verbose", [False, pytest.param(True, marks=pytest.mark.slow)])
def test_local_cluster_is_quiet_unless_verbose(tmp_path, verbose):
    proc = _chase(*(["-v"] if verbose else []), "mc", "demo-pursuit", "--runs", "1", "--quick", "--executor",
                  "dask", "--workers", "1", "--out", str(tmp_path / "mc"), cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.startswith("base: 1 ok, 0 failed")
    dask_lines = [line for line in proc.stderr.splitlines() if "distributed" in line or "dashboard" in line]
    if verbose:
        assert any(line.startswith("INFO distributed.scheduler: ") for line in dask_lines), proc.stderr
        # The scheduler's HTTP server takes a free loopback port, not the dashboard's 8787.
        assert ":8787" not in proc.stderr
    else:
        assert dask_lines == [] and "INFO" not in proc.stderr, proc.stderr


# --- a real scheduler and workers -------------------------------------------------------------


# Runs that differ (a randomised target velocity), so a row stored under another run's index would show.
RANDOMISED = """
[campaign]
runs = 4

[campaign.randomise]
"target.vel" = {low = [-8.0, 4.0, 0.0], high = [-4.0, 10.0, 0.0]}
"""


@pytest.fixture(scope="module")
def demo_file(tmp_path_factory) -> Path:
    """demo-pursuit with a randomised [campaign]: 4 short, different runs."""
    from chase.scenarios.config.scenario import resolve_path

    path = tmp_path_factory.mktemp("scenario") / "demo-random.toml"
    path.write_text(resolve_path("demo-pursuit").read_text() + RANDOMISED)
    return path


@pytest.fixture(scope="module")
def demo_reference(tmp_path_factory, demo_file) -> list[tuple]:
    """``chase mc demo-random.toml --quick --workers 1``: the rows every executor must store."""
    folder = tmp_path_factory.mktemp("demo-reference")
    proc = _chase("mc", str(demo_file), "--quick", "--workers", "1", "--out", "ref", cwd=folder)
    assert proc.returncode == 0, proc.stderr
    stored = rows(folder / "ref" / "runs.sqlite")
    assert len({r[6] for r in stored}) == 4  # four different runs
    return stored


def test_a_run_the_scheduler_gives_up_on_is_reported_and_resume_completes_the_campaign(
        tmp_path, demo_file, demo_reference):
    # allowed-failures 0: the task running on a killed worker is not retried but lost (KilledWorker), as after
    # the default three retries on a cluster whose nodes keep dying under it.
    db = tmp_path / "mc" / "runs.sqlite"
    with dask_cluster(tmp_path, workers=2,
                      scheduler_env={"DASK_DISTRIBUTED__SCHEDULER__ALLOWED_FAILURES": "0"}) as cluster:
        # --scheduler alone implies --executor dask
        argv = ["mc", str(demo_file), "--quick", "--out", "mc"]
        proc = subprocess.Popen([sys.executable, "-m", "chase", *argv, "--scheduler", cluster.address],
                                cwd=tmp_path, text=True, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
        try:
            assert wait_for_rows(db, 1, proc, timeout=300) >= 1, proc.stderr.read() if proc.poll() is not None else ""
            assert proc.poll() is None, "the campaign ended before a worker could be killed"
            stop(cluster.workers[0], first=signal.SIGKILL)
            _, err = proc.communicate(timeout=300)
        finally:
            if proc.poll() is None:
                proc.kill()
        assert proc.returncode == 1, err
        assert err.startswith("chase: ") and len(err.strip().splitlines()) == 1, err
        assert "run(s) lost by the executor" in err and "KilledWorker" in err and "--resume runs the lost ones" in err
        before = rows(db)
        assert 1 <= len(before) < 4 and len(set(_keys(before))) == len(before)
        assert not (tmp_path / "mc" / "summary.json").exists()
        # the same scheduler through the file it wrote
        resumed = _chase(*argv, "--resume", "--scheduler-file", str(cluster.scheduler_file), cwd=tmp_path)
        assert resumed.returncode == 0, resumed.stderr
        assert "INFO" not in resumed.stderr and resumed.stdout.startswith("base: 4 ok, 0 failed")
    after = rows(db)
    assert set(before) <= set(after)  # the rows stored before the loss are kept as they were
    assert _keys(after) == [("base", i) for i in range(4)]
    assert without_timings(after) == without_timings(demo_reference)
    assert {"dist_area", "dist_min", "control_effort"} <= without_timings(after)[0][-1].keys()  # not vacuous


def test_a_scheduler_that_does_not_answer_leaves_no_campaign_folder(tmp_path):
    import dask
    import distributed  # noqa: F401  (its defaults join dask's config now, or leaving config.set drops them)

    with socket.socket() as s:  # a free port nothing listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    out = tmp_path / "mc"
    with dask.config.set({"distributed.comm.timeouts.connect": "1s"}), \
            pytest.raises(OSError, match=f"Timed out trying to connect to tcp://127.0.0.1:{port}"):
        run_campaign("standin", CampaignSpec.from_table(CAMPAIGN_TABLE), standin, out, runs=2, executor="dask",
                     scheduler=f"tcp://127.0.0.1:{port}")
    assert not out.exists()  # an empty store would make the same command ask for --resume


@pytest.mark.slow
@pytest.mark.skipif(shutil.which("openssl") is None, reason="needs openssl to make a certificate")
def test_tls_scheduler_with_dasks_tls_config_equals_a_local_run(tmp_path, demo_file, demo_reference):
    cert, key = tmp_path / "cert.pem", tmp_path / "key.pem"
    subprocess.run(["openssl", "req", "-x509", "-newkey", "rsa:2048", "-nodes", "-keyout", str(key), "-out", str(cert),
                    "-days", "1", "-subj", "/CN=127.0.0.1", "-addext", "subjectAltName=IP:127.0.0.1"],
                   check=True, capture_output=True)
    with dask_cluster(tmp_path, workers=1, tls=(cert, key)) as cluster:
        argv = ["mc", str(demo_file), "--quick", "--scheduler", cluster.address]
        # no TLS settings: refused before anything is written
        refused = _chase(*argv, "--out", "plain", cwd=tmp_path)
        assert refused.returncode == 2 and "needs Dask's TLS configuration" in refused.stderr, refused.stderr
        assert not (tmp_path / "plain").exists()
        # Dask's own configuration, here as environment variables, is all chase reads
        secure = dict(os.environ, DASK_DISTRIBUTED__COMM__TLS__CA_FILE=str(cert),
                      DASK_DISTRIBUTED__COMM__TLS__CLIENT__CERT=str(cert),
                      DASK_DISTRIBUTED__COMM__TLS__CLIENT__KEY=str(key))
        proc = subprocess.run([sys.executable, "-m", "chase", *argv, "--out", "tls"], cwd=tmp_path, env=secure,
                              capture_output=True, text=True, timeout=600)
        assert proc.returncode == 0, proc.stderr
    assert without_timings(rows(tmp_path / "tls" / "runs.sqlite")) == without_timings(demo_reference)


@pytest.mark.slow
def test_ch5_campaign_survives_a_killed_worker_and_equals_a_local_run(tmp_path):
    """The acceptance run of issue #18: 6 runs of both variants, one of two workers killed after the first rows."""
    common = ["mc", "ch5-evasive", "--runs", "6", "--quick"]
    local = _chase(*common, "--workers", "1", "--out", "local", cwd=tmp_path)
    assert local.returncode == 0, local.stderr
    db = tmp_path / "dask" / "runs.sqlite"
    with dask_cluster(tmp_path, workers=2) as cluster:
        proc = subprocess.Popen([sys.executable, "-m", "chase", *common, "--executor", "dask", "--scheduler",
                                 cluster.address, "--out", "dask"], cwd=tmp_path, text=True,
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE)
        try:
            killed_at = wait_for_rows(db, 1, proc, timeout=300)
            assert proc.poll() is None and 1 <= killed_at < 12, proc.stderr.read() if proc.poll() is not None else ""
            stop(cluster.workers[0], first=signal.SIGKILL)
            out, err = proc.communicate(timeout=900)
        finally:
            if proc.poll() is None:
                proc.kill()
        assert cluster.workers[0].poll() is not None and cluster.workers[1].poll() is None
    assert proc.returncode == 0, err
    assert out.startswith("safety: 6 ok, 0 failed")
    stored = rows(db)
    assert sorted(_keys(stored)) == sorted((v, i) for v in ("safety", "no_safety") for i in range(6))
    assert without_timings(stored) == without_timings(rows(tmp_path / "local" / "runs.sqlite"))
