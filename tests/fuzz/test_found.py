"""The cases the fuzz properties found, kept as plain examples (each was a traceback or a broken contract)."""
from __future__ import annotations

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
