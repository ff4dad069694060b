"""`chase solve coop` (thesis 6.3-6.16): the JSON contract, the two solvers agree, one-line input errors."""
from __future__ import annotations

import json

import numpy as np
import pytest

from chase.ocp.cooperative.problem import cooperative_parameters, cooperative_problem
from chase.scenarios.cli.main import main
from chase.scenarios.problems.coop import coop_input

DOC = {
    "uav": {"pos": [-200.0, 50.0, 190.0], "vel": [14.0, 3.0, 0.5]},
    "target": {"pos": [0.0, 0.0, 0.0], "vel": [2.0, 1.0, 0.0]},
    "teammates": [{"pos": [-150.0, 80.0, 200.0], "vel": [14.0, 0.0, 0.0]},
                  {"pos": [-230.0, 20.0, 195.0], "vel": [14.0, 0.0, 0.0]}],
    "params": {"index": 1, "turn_rate_max": None, "n_sam": 300},
}


def _solve(doc, tmp_path, capsys):
    path = tmp_path / "in.json"
    path.write_text(json.dumps(doc))
    code = main(["solve", "coop", "--input", str(path)])
    out = capsys.readouterr()
    return code, (json.loads(out.out) if code == 0 else None), out.err


def test_opti_and_sampling_solve_the_same_combined_cost(tmp_path, capsys):
    answers = {}
    for solver in ("opti", "sampling"):
        code, ans, _ = _solve({**DOC, "solver": solver}, tmp_path, capsys)
        assert code == 0 and ans["problem"] == "coop" and ans["solver"] == solver and ans["success"]
        answers[solver] = ans
    opti, sampling = answers["opti"], answers["sampling"]
    for key in ("u", "cost", "status", "iterations", "solve_time", "theta", "J_tr", "J_avd", "J_alt",
                "separation_uav", "separation_target", "broadcast_pos", "violation"):
        assert key in opti and key in sampling
    # Both costs are the closed-form worst case of one J_comb; IPOPT's is the optimum, the sampler's near it.
    _, params = coop_input({**DOC, "solver": "opti"})
    problem = cooperative_problem(params)
    mates = DOC["teammates"]
    p = cooperative_parameters(params, problem.layout, DOC["uav"]["pos"], DOC["uav"]["vel"], DOC["target"]["pos"],
                               DOC["target"]["vel"], [m["pos"] for m in mates], [m["vel"] for m in mates])
    for ans in (opti, sampling):
        assert float(problem.closed_form(np.array(ans["u"]), p)[0]) == pytest.approx(ans["cost"], rel=1e-9)
        assert np.asarray(problem.constraints(np.array(ans["u"]), p), dtype=float).max() <= 1e-6
    assert opti["cost"] <= sampling["cost"] + 1e-9
    assert sampling["cost"] == pytest.approx(opti["cost"], rel=1e-2)
    assert min(opti["separation_uav"]) >= 6.0 and opti["separation_target"] >= 10.0


def test_a_lone_uav_needs_no_teammates(tmp_path, capsys):
    code, ans, _ = _solve({**DOC, "teammates": [], "params": {}}, tmp_path, capsys)
    assert code == 0 and ans["success"] and ans["separation_uav"] == []


BAD = [
    ({"params": {"w1": 0.7}}, "params.w1: w1 + w2 + w3 must equal 1"),
    ({"params": {"d_min_uav": -6.0}}, "params.d_min_uav: must be > 0"),
    ({"params": {"d_min_target": -10.0}}, "params.d_min_target: must be > 0"),
    ({"params": {"index": 3}}, "params.index: must be an integer in [0, 2]"),
    ({"params": {"gain": 1.0}}, "params.gain: unknown key"),
    ({"uav": {"pos": [0.0, 0.0], "vel": [1.0, 0.0, 0.0]}}, "uav.pos: must be an array of 3 numbers"),
    ({"solver": "gradient"}, "solver: must be one of 'opti', 'sampling'"),
]
"""``(change, words)``: a change of ``DOC`` and the words its one-line error must hold."""


@pytest.mark.parametrize("change, words", BAD)
def test_bad_input_exits_2_with_one_line(change, words, tmp_path, capsys):
    code, _, err = _solve({**DOC, **change}, tmp_path, capsys)
    assert code == 2 and words in err and err.count("\n") == 1
