"""The cases the fuzz properties found, kept as plain examples (each was a traceback or a broken contract)."""
from __future__ import annotations

import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from tests.fuzz.harness import call, sandbox

FOUND = [
    # tomllib recurses once per level: a deep inline table or array in --set was a RecursionError traceback
    (["run", "demo-pursuit", "--set", "uav.g=" + "{a = " * 3000 + "1" + "}" * 3000], "--set uav.g: arrays or tables "
     "nested too deeply"),
    (["run", "demo-pursuit", "--set", "uav.g=" + "[" * 3000 + "1" + "]" * 3000], "--set uav.g: arrays or tables "
     "nested too deeply"),
    # a component's type that is an array or table was looked up in the registry: TypeError, unhashable type
    (["run", "ch3-constraints", "--set", "uav.controller.type=[]"], "controller.type: unknown controller []"),
    (["run", "demo-pursuit", "--set", "target.behaviour.type={a = 1}"], "target.behaviour.type: unknown behaviour"),
    (["run", "ch5-adaptive", "--set", "uav.adaptive.type=[1]"], "uav.adaptive.type: unknown adaptive [1]"),
]


@pytest.mark.parametrize("argv, message", FOUND, ids=range(len(FOUND)))
def test_found_case_exits_2_with_one_line(tmp_path, capfd, argv, message):
    with sandbox(tmp_path) as folder:
        out = folder / "out"
        code, _, err = call(None, [*argv, "--out", str(out)], folder, capfd, out=out)
    assert code == 2 and message in err, err


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
@pytest.mark.parametrize("script", ["python -m chase", "chase"])
def test_a_signal_while_the_command_line_imports_is_an_interrupt(tmp_path, sig, script):
    """Found by the fault tests: a Ctrl-C in the first second or two (NumPy, CasADi, matplotlib importing) was a
    KeyboardInterrupt traceback and exit -2, SIGTERM a silent -15."""
    argv = [sys.executable, "-m", "chase"] if script != "chase" else [str(Path(sys.executable).with_name("chase"))]
    proc = subprocess.Popen([*argv, "list"], cwd=tmp_path, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            text=True)
    time.sleep(0.4)  # well inside the imports (about 1.5 s of them)
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 128 + sig and err == f"chase: interrupted ({sig.name}); no output written\n", err
    assert list(tmp_path.iterdir()) == []
