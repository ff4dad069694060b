"""A damaged or busy ``runs.sqlite`` is one line naming the file and what to do, exit 2, and is left as it was."""
from __future__ import annotations

import sqlite3
import subprocess
import sys

import pytest

from chase.scenarios.campaigns.store import CampaignError, RunStore
from chase.scenarios.cli.main import main

MC = ["mc", "ch5-evasive", "--runs", "2", "--quick", "--workers", "1", "--resume"]


def _damage_zeros(path):
    path.write_bytes(bytes(8192))


def _damage_folder(path):
    path.mkdir()


def _damage_identity(path):
    with RunStore(path) as store:
        store.set_identity({"scenario": "x"})
    with sqlite3.connect(path) as db:
        db.execute("UPDATE campaign SET value = '{not json' WHERE key = 'identity'")


@pytest.mark.parametrize("damage, message", [
    (_damage_zeros, "not a readable campaign store (file is not a database); move it away"),
    (_damage_folder, "not a file; a campaign store is the file runs.sqlite, move this away"),
    (_damage_identity, "its campaign identity is damaged (not a JSON object); move the store away"),
], ids=["zero-filled", "a folder", "identity not JSON"])
def test_a_damaged_store_is_one_line_and_left_alone(tmp_path, capsys, damage, message):
    out = tmp_path / "mc"
    out.mkdir()
    store = out / "runs.sqlite"
    damage(store)
    before = sorted(p.name for p in out.iterdir())
    assert main([*MC, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f"{store}: {message}" in err and "Traceback" not in err, err
    assert sorted(p.name for p in out.iterdir()) == before


def test_a_second_writer_is_refused_while_the_first_holds_the_store(tmp_path):
    path = tmp_path / "runs.sqlite"
    with RunStore(path):
        # Another process (flock is per open file, so a second open in this one would be refused too).
        other = subprocess.run([sys.executable, "-c", "import sys; from pathlib import Path; "
                                "from chase.scenarios.campaigns.store import RunStore; RunStore(Path(sys.argv[1]))",
                                str(path)], capture_output=True, text=True)
        assert other.returncode != 0 and "another chase process is writing this campaign" in other.stderr
    with RunStore(path) as store:  # released on close
        assert store.identity() is None


def test_the_lock_is_released_when_a_store_fails_to_open(tmp_path):
    path = tmp_path / "runs.sqlite"
    _damage_zeros(path)
    with pytest.raises(CampaignError, match="not a readable campaign store"):
        RunStore(path)
    path.unlink()
    with RunStore(path) as store:
        assert store.done() == set()
