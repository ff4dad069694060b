"""Monte Carlo campaigns: seeding, storage, resume after SIGKILL, executors agree, failures kept."""
from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from chase.scenarios.campaigns.runner import plan_tasks, run_campaign
from chase.scenarios.campaigns.store import dumps
from chase.scenarios.config.campaign import CampaignSpec, run_seed, run_seed_sequences
from tests.support import ROOT
from tests.support.campaign_standin import CAMPAIGN_TABLE
from tests.support.campaign_standin import run as standin
from tests.support.campaign_store import rows as _rows
from tests.support.campaign_store import wait_for_rows, without_timings
from tests.support.dask_cluster import dask_cluster

CAMPAIGN = CampaignSpec.from_table(CAMPAIGN_TABLE)


# --- seeds and the [campaign] table ---------------------------------------------------------


def test_run_seeds_depend_only_on_campaign_seed_and_index():
    short = plan_tasks(standin, "s", CAMPAIGN, runs=3, seed=7, quick=False)
    long = plan_tasks(standin, "s", CAMPAIGN, runs=5, seed=7, quick=False)
    assert long[: len(short)] == short
    other = plan_tasks(standin, "s", CAMPAIGN, runs=3, seed=8, quick=False)
    assert {t.seed for t in other}.isdisjoint({t.seed for t in short})
    # Paired variants: run i of every variant shares the seed and the sampled initial conditions.
    by_index: dict[int, list] = {}
    for t in long:
        by_index.setdefault(t.index, []).append(t)
    for tasks in by_index.values():
        assert [t.variant for t in tasks] == ["slow", "fast"]
        assert len({t.seed for t in tasks}) == 1
        assert tasks[0].overrides[:3] == tasks[1].overrides[:3]
    # The integer seed is the one documented: generate_state of the i-th spawned sequence.
    sequences = np.random.SeedSequence(7).spawn(5)
    assert [t.seed for t in long[::2]] == [int(s.generate_state(1, np.uint64)[0] >> np.uint64(1)) for s in sequences]
    assert [run_seed(s) for s in run_seed_sequences(7, 5)] == [t.seed for t in long[::2]]


def test_randomised_values_follow_their_distributions():
    spec = CampaignSpec.from_table({"randomise": {"a": {"low": [1, 10], "high": [2, 30]},
                                                  "b": {"mean": 5.0, "std": 0.5}}})
    tasks = plan_tasks(standin, "s", spec, runs=400, seed=3, quick=False)
    a = np.array([dict(t.overrides)["a"] for t in tasks])
    b = np.array([dict(t.overrides)["b"] for t in tasks])
    assert np.all(a >= [1, 10]) and np.all(a <= [2, 30])
    # Four standard errors of the mean of 400 uniform draws: 4 width / sqrt(12 * 400).
    assert np.all(np.abs(a.mean(axis=0) - [1.5, 20.0]) < 4 * np.array([1.0, 20.0]) / math.sqrt(12 * 400))
    assert abs(b.mean() - 5.0) < 4 * 0.5 / math.sqrt(400)
    assert abs(b.std(ddof=1) - 0.5) < 0.1


def test_nested_tables_flatten_to_dotted_keys():
    spec = CampaignSpec.from_table({"randomise": {"target": {"speed": {"low": 5, "high": 7}}},
                                    "variants": {"gust": {"wind": {"gust": {"speed": [5, 0, 0]}}}, "calm": {}}})
    assert [k for k, _ in spec.randomise] == ["target.speed"]
    assert spec.variants == (("gust", (("wind.gust.speed", [5, 0, 0]),)), ("calm", ()))


@pytest.mark.parametrize(
    "table, match",
    [
        ({"runz": 3}, r"campaign\.runz: unknown key"),
        ({"runs": 0}, r"campaign\.runs: must be an integer >= 1"),
        ({"seed": -1}, r"campaign\.seed: must be an integer >= 0"),
        ({"randomise": {"x": {"low": 2, "high": 1}}}, r"campaign\.randomise\.x: must satisfy low <= high"),
        ({"randomise": {"x": {"low": [0, 0], "high": [1]}}}, r"campaign\.randomise\.x: both bounds"),
        ({"randomise": {"x": {"mean": 0, "std": -1}}}, r"campaign\.randomise\.x\.std: must be >= 0"),
        ({"randomise": {"x": {"low": 0, "hi": 1}}}, r"campaign\.randomise\.x: must be \{low"),
        ({"randomise": {"x": 3}}, r"campaign\.randomise\.x: must be \{low"),
        ({"randomise": {"x": {"low": 0, "high": math.nan}}}, r"campaign\.randomise\.x\.high: must be finite"),
        ({"variants": {"a": 3}}, r"campaign\.variants\.a: must be a table"),
        ({"histograms": "area"}, r"campaign\.histograms: must be a list"),
    ],
)
def test_bad_campaign_tables_are_rejected_naming_the_key(table, match):
    with pytest.raises(ValueError, match=match):
        CampaignSpec.from_table(table)


# --- executors give the same campaign -------------------------------------------------------


def _campaign(out: Path, **kwargs) -> dict:
    kwargs.setdefault("runs", 6)
    return run_campaign("standin", CAMPAIGN, standin, out, **kwargs)


@pytest.fixture(scope="module")
def reference(tmp_path_factory) -> Path:
    """The campaign run serially in this process: the reference the other executors must match."""
    out = tmp_path_factory.mktemp("reference")
    _campaign(out, workers=1)
    return out


def test_campaign_writes_rows_csv_summary_and_histograms(reference):
    rows = _rows(reference / "runs.sqlite")
    assert [(r[0], r[1]) for r in rows] == sorted((v, i) for v in ("slow", "fast") for i in range(6))
    assert all(r[3] == "ok" and r[4] is None for r in rows)
    summary = json.loads((reference / "summary.json").read_text())
    fast, slow = summary["variants"]["fast"], summary["variants"]["slow"]
    assert fast["ok"] == slow["ok"] == 6 and fast["failed"] == slow["failed"] == 0
    # The statistics are those of the stored metrics.
    areas = [json.loads(r[6])["area"] for r in rows if r[0] == "fast"]
    stats = fast["metrics"]["area"]
    assert stats["n"] == 6
    np.testing.assert_allclose([stats["mean"], stats["std"], stats["min"], stats["median"], stats["max"]],
                               [np.mean(areas), np.std(areas, ddof=1), min(areas), np.median(areas), max(areas)])
    # The faster pursuer closes in sooner on the same initial conditions: a paired difference < 0.
    assert summary["paired"]["fast - slow"]["area"]["max"] < 0
    assert sum(fast["metrics"]["outcome"]["counts"].values()) == 6
    csv_lines = (reference / "runs.csv").read_text().splitlines()
    assert len(csv_lines) == 1 + 12 and csv_lines[0].startswith("variant,run_index,seed,status,error")
    for name in ("area", "d_mean"):
        png = reference / f"hist_{name}.png"
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_two_workers_give_the_same_summary_as_one(reference, tmp_path):
    _campaign(tmp_path, workers=2)
    assert (tmp_path / "summary.json").read_text() == (reference / "summary.json").read_text()
    assert without_timings(_rows(tmp_path / "runs.sqlite")) == without_timings(_rows(reference / "runs.sqlite"))


def test_dask_local_cluster_gives_the_same_numbers(reference, tmp_path):
    _campaign(tmp_path, executor="dask", workers=2)
    assert (tmp_path / "summary.json").read_text() == (reference / "summary.json").read_text()


def test_dask_external_scheduler_and_worker_give_the_same_numbers(reference, tmp_path):
    with dask_cluster(tmp_path, workers=1) as cluster:
        out = tmp_path / "mc"
        _campaign(out, executor="dask", scheduler=cluster.address)
        assert (out / "summary.json").read_text() == (reference / "summary.json").read_text()


# --- no data lost ---------------------------------------------------------------------------


def test_sigkill_then_resume_loses_nothing_and_duplicates_nothing(tmp_path):
    runs, out = 30, tmp_path / "mc"
    db = out / "runs.sqlite"
    cmd = [sys.executable, "-m", "tests.support.campaign_standin", str(out), "--runs", str(runs), "--workers", "2",
           "--steps", "3000"]
    proc = subprocess.Popen(cmd, start_new_session=True, stderr=subprocess.PIPE, text=True, cwd=ROOT)
    try:
        wait_for_rows(db, 6, proc, timeout=60)
        assert proc.poll() is None, f"the campaign ended before it could be killed: {proc.stderr.read()}"
    finally:
        os.killpg(proc.pid, signal.SIGKILL)  # the campaign and its pool workers, mid-run
        proc.wait()
    before = _rows(db)
    assert 6 <= len(before) < 2 * runs
    assert not (out / "summary.json").exists()

    with pytest.raises(ValueError, match="already holds a campaign; pass --resume"):
        run_campaign("standin", CampaignSpec.from_table(_kill_table()), standin, out, runs=runs)
    with pytest.raises(ValueError, match="--resume: .* holds a different campaign"):
        run_campaign("standin", CAMPAIGN, standin, out, runs=runs, resume=True)
    summary = run_campaign("standin", CampaignSpec.from_table(_kill_table()), standin, out, runs=runs, resume=True)

    after = _rows(db)
    keys = [(r[0], r[1]) for r in after]
    assert len(after) == 2 * runs and len(set(keys)) == len(keys)
    assert set(keys) == {(v, i) for v in ("slow", "fast") for i in range(runs)}
    assert set(before) <= set(after)  # earlier rows unchanged, wall time included
    assert summary["variants"]["fast"]["ok"] == summary["variants"]["slow"]["ok"] == runs
    # Rows from before the kill and after the resume hold what their tasks compute afresh.
    tasks = {(t.variant, t.index): t for t in plan_tasks(standin, "standin", CampaignSpec.from_table(_kill_table()),
                                                          runs=runs, seed=0, quick=False)}
    resumed = [r for r in after if r not in set(before)]
    for row in before[:4] + resumed[-4:]:
        task = tasks[row[0], row[1]]
        assert row[2] == task.seed
        assert json.loads(row[6]) == json.loads(dumps(standin(task.scenario, task.overrides, task.seed, False)))


def _kill_table() -> dict:
    """The table ``campaign_standin.main`` builds for ``--steps 3000``."""
    return dict(CAMPAIGN_TABLE, variants={"slow": {"uav.speed": 11.0, "steps": 3000},
                                      "fast": {"uav.speed": 16.0, "steps": 3000}})


# --- failed runs ----------------------------------------------------------------------------


def test_a_run_that_raises_is_stored_as_failed_and_the_campaign_goes_on(tmp_path):
    # A speed range reaching below zero: those runs fail the stand-in's validation; a NaN
    # override fails every run of its variant.
    spec = CampaignSpec.from_table({
        "randomise": {"uav.speed": {"low": -6.0, "high": 20.0}},
        "variants": {"plain": {}, "nan": {"target.speed": math.nan}},
    })
    summary = run_campaign("standin", spec, standin, tmp_path, runs=10, workers=1)
    rows = _rows(tmp_path / "runs.sqlite")
    speeds = {r[1]: dict(json.loads(r[5]))["uav.speed"] for r in rows if r[0] == "plain"}
    expected_failed = sorted(i for i, s in speeds.items() if s <= 0)
    assert 0 < len(expected_failed) < 10
    plain = {r[1]: r for r in rows if r[0] == "plain"}
    for i, r in plain.items():
        if i in expected_failed:
            assert r[3] == "failed" and r[4].startswith("ValueError: uav.speed: must be finite and > 0")
            assert json.loads(r[6]) == {}
        else:
            assert r[3] == "ok" and r[4] is None and json.loads(r[6])["area"] > 0
    nan_rows = {r[1]: r for r in rows if r[0] == "nan"}
    assert len(nan_rows) == 10 and all(r[3] == "failed" for r in nan_rows.values())
    for i, r in nan_rows.items():
        key = "uav.speed" if i in expected_failed else "target.speed"
        assert r[4].startswith(f"ValueError: {key}: must be finite and > 0")
    assert summary["variants"]["plain"]["failed"] == len(expected_failed)
    assert summary["variants"]["plain"]["ok"] == 10 - len(expected_failed)
    assert summary["variants"]["plain"]["metrics"]["area"]["n"] == 10 - len(expected_failed)
    assert summary["variants"]["nan"]["failed"] == 10 and summary["variants"]["nan"]["ok"] == 0
    csv_text = (tmp_path / "runs.csv").read_text()
    assert csv_text.count(",failed,") == 10 + len(expected_failed)


# --- the real engine: `chase mc` ------------------------------------------------------------

CAMPAIGN_TOML = """
[campaign]
runs = 4
histograms = ["dist_area", "control_effort"]

[campaign.randomise]
"uav.pos" = {low = [-5000.0, -200.0, 100.0], high = [0.0, 200.0, 200.0]}
"target.vel" = {low = [-8.0, 4.0, 0.0], high = [-4.0, 10.0, 0.0]}

[campaign.variants]
pn3 = {"uav.controller.gain" = 3.0}
pn5 = {"uav.controller.gain" = 5.0}
"""


def _chase(capsys, *argv: str) -> tuple[int, str, str]:
    """``chase ARGV`` in this process: exit status, stdout, stderr."""
    from chase.scenarios.cli.main import main

    try:
        code = main(list(argv))
    except SystemExit as exc:  # argparse's own errors
        code = exc.code
    captured = capsys.readouterr()
    return code, captured.out, captured.err


@pytest.fixture(scope="module")
def demo_campaign_file(tmp_path_factory) -> Path:
    """The bundled demo-pursuit scenario with a [campaign] table: random UAV start and target velocity."""
    from chase.scenarios.config.scenario import resolve_path

    path = tmp_path_factory.mktemp("scenario") / "demo-mc.toml"
    path.write_text(resolve_path("demo-pursuit").read_text() + CAMPAIGN_TOML)
    return path


def test_quick_campaign_of_a_bundled_scenario(capsys, tmp_path):
    code, out, err = _chase(capsys, "mc", "demo-pursuit", "--runs", "8", "--quick", "--workers", "2",
                            "--out", str(tmp_path))
    assert code == 0, err
    rows = _rows(tmp_path / "runs.sqlite")
    assert len(rows) == 8 and all(r[3] == "ok" for r in rows)
    from chase.scenarios.config.scenario import load_scenario

    quick = load_scenario("demo-pursuit", quick=True)
    for r in rows:
        m = json.loads(r[6])
        assert m["duration"] == pytest.approx(quick.duration)  # --quick reached the closed loop
        assert m["dist_min"] <= m["dist_mean"] <= m["dist_max"]
        assert m["solver_failures"] == 0
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["scenario"] == "demo-pursuit" and summary["variants"]["base"]["ok"] == 8
    assert (tmp_path / "hist_dist_area.png").stat().st_size > 10_000
    assert out.splitlines()[0].startswith("base: 8 ok, 0 failed; dist_area ")


def test_randomised_starts_reach_the_engine_and_out_of_range_draws_fail(capsys, tmp_path, demo_campaign_file):
    code, _, err = _chase(capsys, "mc", str(demo_campaign_file), "--quick", "--workers", "1", "--out",
                          str(tmp_path), "--seed", "5")
    assert code == 0, err
    rows = _rows(tmp_path / "runs.sqlite")
    assert len(rows) == 8
    by_key = {(r[0], r[1]): r for r in rows}
    from chase.scenarios.campaigns.task import read_scenario_file
    from chase.scenarios.config.scenario import scenario_from_table

    base = scenario_from_table(read_scenario_file(demo_campaign_file)[0], quick=True)
    arena_lo = base.arena.lo[0]
    outside = 0
    for (variant, _index), r in by_key.items():
        overrides = dict(json.loads(r[5]))
        assert overrides["uav.controller.gain"] == (3.0 if variant == "pn3" else 5.0)
        if overrides["uav.pos"][0] < arena_lo:
            # Drawn outside the arena: the engine's own validation rejects it, the campaign goes on.
            outside += 1
            assert r[3] == "failed" and "uav.pos" in r[4] and "outside the arena" in r[4]
            continue
        assert r[3] == "ok", r[4]
        m = json.loads(r[6])
        # Sample 0 is the drawn start: the largest tracking distance of a closing pursuer.
        d0 = np.linalg.norm(np.subtract(base.target[0].pos, overrides["uav.pos"]))
        assert m["dist_max"] == pytest.approx(d0, rel=1e-12)
        # The ground target keeps its drawn velocity: its path is |v| times the duration.
        assert m["target0.path_length"] == pytest.approx(np.linalg.norm(overrides["target.vel"]) * m["duration"],
                                                         rel=1e-9)
    assert 0 < outside < 8
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert sum(v["failed"] for v in summary["variants"].values()) == outside
    # Paired runs: both variants of a run start from the same draw.
    for index in range(4):
        a, b = dict(json.loads(by_key["pn3", index][5])), dict(json.loads(by_key["pn5", index][5]))
        assert a["uav.pos"] == b["uav.pos"] and a["target.vel"] == b["target.vel"]


def test_engine_campaign_is_the_same_with_one_or_two_workers(capsys, tmp_path, demo_campaign_file):
    # Inside the arena only, so every run completes and the comparison covers all metrics.
    path = tmp_path / "inside.toml"
    path.write_text(demo_campaign_file.read_text().replace("[-5000.0, -200.0, 100.0]", "[-400.0, -200.0, 100.0]"))
    summaries = []
    for workers in ("1", "2"):
        out = tmp_path / f"w{workers}"
        code, _, err = _chase(capsys, "mc", str(path), "--runs", "2", "--quick", "--workers", workers,
                              "--out", str(out))
        assert code == 0, err
        summaries.append((out / "summary.json").read_text())
    assert summaries[0] == summaries[1]
    assert json.loads(summaries[0])["variants"]["pn5"]["ok"] == 2


@pytest.mark.parametrize(
    "argv, message",
    [
        (["no-such-scenario"], "unknown scenario 'no-such-scenario'"),
        (["demo-pursuit", "--runs", "0"], "--runs: must be >= 1"),
        (["demo-pursuit", "--workers", "0"], "--workers: must be >= 1"),
        (["demo-pursuit", "--seed", "-3"], "--seed: must be >= 0"),
        (["demo-pursuit", "--executor", "local", "--scheduler", "tcp://127.0.0.1:8786"],
         "--scheduler: needs --executor dask (or no --executor), got --executor local"),
        (["demo-pursuit", "--executor", "dask", "--scheduler", "tcp://:8786"], "--scheduler: must be SCHEME://HOST:PORT"),
        (["demo-pursuit", "--executor", "dask", "--scheduler", "foo://x:1"], "unknown scheme 'foo' in 'foo://x:1'"),
        (["demo-pursuit", "--executor", "dask", "--scheduler", "tcp://host:notaport"], "no port (an integer 1-65535)"),
        (["demo-pursuit", "--executor", "dask", "--scheduler", ""], "--scheduler: must be SCHEME://HOST:PORT"),
        (["demo-pursuit", "--scheduler", "tcp://127.0.0.1:8786", "--scheduler-file", "s.json"],
         "argument --scheduler-file: not allowed with argument --scheduler"),
        (["demo-pursuit", "--scheduler", "tls://scheduler.example.org:8786"],
         "--scheduler tls://scheduler.example.org:8786: needs Dask's TLS configuration: distributed.comm.tls.ca-file"),
        (["demo-pursuit", "--scheduler-file", "no-such-folder/scheduler.json"],
         "--scheduler-file no-such-folder/scheduler.json: cannot read it: No such file or directory"),
        (["demo-pursuit", "--executor", "ray"], "invalid choice: 'ray'"),
    ],
)
def test_bad_command_lines_exit_2_with_one_line(capsys, tmp_path, argv, message):
    code, _, err = _chase(capsys, "mc", *argv, "--out", str(tmp_path / "mc"))
    assert code == 2
    assert len(err.strip().splitlines()) == 1 and message in err
    assert not (tmp_path / "mc").exists()


@pytest.mark.parametrize(
    "content, message",
    [
        ("{not json", "not a Dask scheduler file (JSON with an \"address\"): Expecting property name"),
        ('{"type": "Scheduler"}', 'not a Dask scheduler file (JSON with an "address" string)'),
        ('["tcp://127.0.0.1:8786"]', 'not a Dask scheduler file (JSON with an "address" string)'),
        ('{"address": "tcp://127.0.0.1"}', "scheduler.json: must be SCHEME://HOST:PORT with SCHEME one of"),
    ],
)
def test_bad_scheduler_files_exit_2_with_one_line(capsys, tmp_path, content, message):
    path = tmp_path / "scheduler.json"
    path.write_text(content)
    code, _, err = _chase(capsys, "mc", "demo-pursuit", "--scheduler-file", str(path), "--out", str(tmp_path / "mc"))
    assert code == 2 and len(err.strip().splitlines()) == 1, err
    assert err.startswith(f"chase: error: --scheduler-file {path}") and message in err, err
    assert not (tmp_path / "mc").exists()


@pytest.mark.parametrize(
    "campaign, message",
    [
        ('[campaign.randomise]\n"uav.speed" = {low = 1, high = 2}\n', "campaign.variants.base (randomised keys"),
        ('[campaign.randomise]\n"uav.pos" = {low = [0, 0, 0], high = [1, 1]}\n', "both bounds must have the same"),
        ('[campaign.variants]\nfast = {"uav.v_max" = -5.0}\n', "campaign.variants.fast"),
        ("[campaign]\nrunz = 3\n", "campaign.runz: unknown key"),
    ],
)
def test_bad_campaign_tables_exit_2_with_one_line(capsys, tmp_path, campaign, message):
    from chase.scenarios.config.scenario import resolve_path

    path = tmp_path / "bad.toml"
    path.write_text(resolve_path("demo-pursuit").read_text() + "\n" + campaign)
    code, _, err = _chase(capsys, "mc", str(path), "--runs", "2", "--out", str(tmp_path / "mc"))
    assert code == 2 and len(err.strip().splitlines()) == 1 and message in err, err
    assert not (tmp_path / "mc").exists()


def test_an_existing_campaign_folder_needs_resume(capsys, tmp_path):
    args = ("mc", "demo-pursuit", "--runs", "1", "--quick", "--workers", "1", "--out", str(tmp_path))
    assert _chase(capsys, *args)[0] == 0
    code, _, err = _chase(capsys, *args)
    assert code == 2 and "pass --resume" in err and len(err.strip().splitlines()) == 1
    code, out, err = _chase(capsys, *args, "--resume", "--runs", "2")
    assert code == 0, err
    assert len(_rows(tmp_path / "runs.sqlite")) == 2 and out.startswith("base: 2 ok")


def test_a_folder_holding_something_else_is_refused(tmp_path):
    (tmp_path / "notes.txt").write_text("not a campaign")
    with pytest.raises(ValueError, match="does not hold a chase campaign"):
        run_campaign("standin", CAMPAIGN, standin, tmp_path, runs=1)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["notes.txt"]
