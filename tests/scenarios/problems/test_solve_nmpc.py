"""``chase solve nmpc`` (thesis 7.8-7.10): the JSON contract checked against the problem's own equations,
an independent KKT solve, the backends agreeing, and one-line errors for bad input."""
from __future__ import annotations

import json

import numpy as np
import pytest

from chase.scenarios.cli.main import main
from chase.scenarios.problems.nmpc import nmpc_problem
from chase.scenarios.problems.solve import answer, prepare
from tests.ocp.test_nmpc import kkt_solution

DOC = {"uav": {"pos": [0.0, 0.0, 100.0], "vel": [12.0, 0.0, 0.0]},
       "target": {"pos": [60.0, 40.0, 90.0], "vel": [0.0, 4.0, 0.0]},
       "params": {"N": 15, "dt": 0.2, "u_min": [-3.0, -3.0, -1.0], "u_max": [3.0, 3.0, 1.0], "v_max": 16.0,
                  "w_pos": 1.0, "w_u": 0.1, "w_final": 10.0}}



def solve_nmpc_json(doc):
    """What ``chase solve nmpc`` prints for ``doc``."""
    header, solve = prepare("nmpc", doc)
    return answer(header, solve())

def zoh(dt: float) -> tuple[np.ndarray, np.ndarray]:
    """The exact ZOH of the 3D double integrator, written out."""
    eye = np.eye(3)
    F = np.block([[eye, dt * eye], [np.zeros((3, 3)), eye]])
    G = np.vstack([0.5 * dt**2 * eye, dt * eye])
    return F, G


def test_answer_is_a_plan_of_the_problem_with_its_cost():
    out = solve_nmpc_json(DOC)
    p = DOC["params"]
    U, X = np.array(out["U"]), np.array(out["X"])
    assert out["success"] and out["backend"] == "ipopt" and out["iterations"] > 0 and out["solve_time"] > 0
    assert U.shape == (15, 3) and X.shape == (16, 6)
    np.testing.assert_allclose(out["u"], U[0])
    np.testing.assert_allclose(X[0], [*DOC["uav"]["pos"], *DOC["uav"]["vel"]], atol=1e-9)
    F, G = zoh(p["dt"])
    np.testing.assert_allclose(X[1:], X[:-1] @ F.T + U @ G.T, atol=1e-8)
    assert np.all(U >= np.array(p["u_min"]) - 1e-7) and np.all(U <= np.array(p["u_max"]) + 1e-7)
    assert np.all(np.linalg.norm(X[1:, 3:], axis=1) <= p["v_max"] + 1e-6)
    r = np.array(DOC["target"]["pos"]) + np.outer(np.arange(16) * p["dt"], DOC["target"]["vel"])
    e = X[:, :3] - r
    cost = (np.sum(e[:-1] ** 2) * p["w_pos"] + np.sum(U**2) * p["w_u"]) * p["dt"] + p["w_final"] * np.sum(e[-1] ** 2)
    assert out["cost"] == pytest.approx(cost, rel=1e-9)
    assert np.abs(U).max() == pytest.approx(3.0, abs=1e-6)  # the box is active: a real constrained problem


def test_unconstrained_answer_matches_the_kkt_system():
    doc = {**DOC, "params": {**DOC["params"], "u_min": [-1e4] * 3, "u_max": [1e4] * 3, "v_max": 1e5}}
    out = solve_nmpc_json(doc)
    x0, p_q, v_q, params = nmpc_problem(doc)
    R = p_q + np.outer(np.arange(params.N + 1) * params.dt, v_q)
    X, U = kkt_solution(x0, R, params)
    np.testing.assert_allclose(out["U"], U, atol=1e-6)
    np.testing.assert_allclose(out["X"], X, atol=1e-6)


def test_defaults_are_the_canonical_problem():
    _, _, _, params = nmpc_problem({"uav": DOC["uav"], "target": DOC["target"]})
    assert (params.N, params.dt, params.v_max) == (20, 0.1, 20.0)
    assert (params.w_pos, params.w_u, params.w_final) == (1.0, 0.1, 10.0)
    assert params.u_min == (-5.0,) * 3 and params.u_max == (5.0,) * 3 and params.backend.name == "ipopt"


@pytest.mark.parametrize("backend", ["fatrop", "sqpmethod", "osqp"])
def test_backends_agree_on_the_first_control(backend):
    ipopt = solve_nmpc_json(DOC)
    other = solve_nmpc_json({**DOC, "backend": backend})
    assert other["success"] and other["backend"] == backend
    np.testing.assert_allclose(other["u"], ipopt["u"], atol=1e-5)


def test_gradient_backend_solves_the_same_problem_as_ipopt():
    """``"backend": "gradient"`` (thesis 7.3.2) on the JSON path: the same fields, IPOPT's first control."""
    ipopt = solve_nmpc_json(DOC)
    gradient = solve_nmpc_json({**DOC, "backend": "gradient"})
    assert set(ipopt) <= set(gradient)
    assert gradient["success"] and gradient["status"] == "converged" and gradient["backend"] == "gradient"
    np.testing.assert_allclose(gradient["u"], ipopt["u"], atol=1e-3)
    X = np.array(gradient["X"])
    assert np.all(np.linalg.norm(X[1:, 3:], axis=1) <= DOC["params"]["v_max"] + 1e-6)
    assert np.abs(np.array(gradient["U"])).max() == pytest.approx(3.0, abs=1e-9)  # the box is active here too
    assert gradient["projected_gradient"] <= 1e-6 and gradient["violation"] <= 1e-7


BAD = [
    ({"params": {"N": 0}}, r"^params.N: must be an integer >= 1, got 0$"),
    ({"params": {"N": 2.5}}, r"^params.N: must be an integer >= 1, got 2.5$"),
    ({"params": {"N": 1000000}}, r"^params.N: must be an integer <= 1000, got 1000000$"),
    ({"params": {"N": 2**63}}, r"^params.N: must be an integer <= 1000, got 9223372036854775808$"),
    ({"params": {"dt": 0}}, r"^params.dt: must be in \(0, 100\], got 0.0$"),
    ({"params": {"w_pos": -1}}, r"^params.w_pos: must be >= 0, got -1.0$"),
    ({"params": {"u_min": [1, 0, 0], "u_max": [0, 0, 0]}}, r"^params.u_min\[0\]: must be <= u_max\[0\], got 1 > 0$"),
    ({"params": {"u_min": [1, 0]}}, r"^params.u_min: must be an array of 3 numbers, got \[1, 0\]$"),
    ({"params": {"v_max": "fast"}}, r'^params.v_max: must be a finite number, got "fast"$'),
    ({"params": {"horizon": 5}}, r"^params.horizon: unknown key \(allowed: N, dt"),
    ({"backend": "knitro"}, r"^backend: must be one of 'ipopt', 'fatrop', 'sqpmethod'"),
    ({"uav": {"pos": [0, 0, 0]}}, r"^uav.vel: required key missing$"),
    ({"extra": 1}, r"^input.extra: unknown key"),
]
"""``(change, message)``: a change of ``DOC`` and the one line it must fail with."""


@pytest.mark.parametrize("change, message", BAD)
def test_bad_input_is_one_line_naming_the_key(change, message):
    with pytest.raises(ValueError, match=message):
        solve_nmpc_json({**DOC, **change})


def test_chase_solve_nmpc_prints_the_answer(tmp_path, capsys):
    path = tmp_path / "nmpc.json"
    path.write_text(json.dumps(DOC))
    assert main(["solve", "nmpc", "--input", str(path)]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["problem"] == "nmpc" and out["success"]
    assert np.array(out["U"]).shape == (15, 3) and np.array(out["X"]).shape == (16, 6)
    np.testing.assert_allclose(out["u"], solve_nmpc_json(DOC)["u"], atol=1e-9)


def test_chase_solve_nmpc_bad_input_exits_2(tmp_path, capsys):
    path = tmp_path / "bad.json"
    path.write_text(json.dumps({**DOC, "params": {"dt": -0.1}}))
    assert main(["solve", "nmpc", "--input", str(path)]) == 2
    captured = capsys.readouterr()
    assert captured.out == "" and captured.err == "chase: error: params.dt: must be in (0, 100], got -0.1\n"
