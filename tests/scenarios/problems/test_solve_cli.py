"""``chase solve minmax|evader|altitude``: the JSON contract (``chase solve --help``) against independent numpy.

The worst cases are recomputed here from the thesis' definitions (3.13)-(3.15)
and (3.20)-(3.23) on a dense theta grid, and the UAV's limits from (3.9) and
(3.10)-(3.11), without the closed forms or the models the solvers use.
"""
from __future__ import annotations

import io
import json
import math
import signal
import subprocess
import sys

import numpy as np
import pytest

from chase.models.params import FixedWingParams
from chase.ocp.minmax.tracker import TrackerParams
from chase.scenarios.cli.main import main
from chase.solvers.sampling import build_tracker

THETA = np.linspace(0.0, 2.0 * np.pi, 20001)[:-1]
E = np.column_stack([np.cos(THETA), np.sin(THETA)])

MINMAX = {"uav": {"pos": [0.0, 0.0], "vel": [15.0, 2.0]}, "target": {"pos": [150.0, 80.0], "vel": [8.0, -4.0]},
          "params": {"dt": 2.0, "v_min": 10.0, "v_max": 20.0, "r_min": 100.0, "ux": [-5.0, 6.0], "uy": [-5.0, 5.0],
                     "v_gmax": 12.5, "bank_max": math.pi / 4, "turn_rate_max": None, "target_model": "kim"},
          "solver": "opti"}
EVADER = {"uav": {"pos": [0.0, 0.0], "vel": [15.0, 2.0]}, "target": {"pos": [150.0, 80.0], "vel": [8.0, -4.0]},
          "params": {"v_gmax": 12.5, "ax": [-4.0, 6.0], "ay": [-4.0, 6.0], "v_max": 20.0}, "solver": "opti"}
ALTITUDE = {"uav": {"pos": [1000.0, 1000.0, 50.0], "vel": [25.0, 0.0, 0.0]},
            "target": {"pos": [0.0, 50.0, 0.0], "vel": [10.0, 0.0, 0.0]}, "params": {"z_d": 300.0, "h": 20.0}}


def _run(tmp_path, capsys, problem: str, doc: dict | str, *extra: str) -> tuple[int, str, str]:
    path = tmp_path / "input.json"
    path.write_text(doc if isinstance(doc, str) else json.dumps(doc), encoding="latin-1")
    code = main(["solve", problem, "--input", str(path), *extra])
    out = capsys.readouterr()
    return code, out.out, out.err


def _with(doc: dict, **params) -> dict:
    new = json.loads(json.dumps(doc))
    new["params"].update(params)
    return new


def tracker_worst(u: np.ndarray, doc: dict) -> float:
    """max over a dense theta grid of J = |p_g1 - p_a1|^2 + |p_g1 - p_a2|^2 (kim), Euler prediction."""
    p = doc["params"]
    dt = p["dt"]
    p_a, v_a = np.array(doc["uav"]["pos"]), np.array(doc["uav"]["vel"])
    p_g = np.array(doc["target"]["pos"])
    p_a1 = p_a + v_a * dt
    p_a2 = p_a1 + (v_a + u * dt) * dt
    p_g1 = p_g + p["v_gmax"] * dt * E
    return float(np.max(np.sum((p_g1 - p_a1) ** 2, axis=1) + np.sum((p_g1 - p_a2) ** 2, axis=1)))


def uav_violation(u: np.ndarray, doc: dict) -> float:
    """Largest violation of (3.9a-c, e) with the bank limit folded into r_eff (3.10a-3.11), m/s or m/s^2."""
    p = doc["params"]
    v = np.array(doc["uav"]["vel"])
    s = np.hypot(*v)
    t, n = v / s, np.array([-v[1], v[0]]) / s
    a_t, a_n = u @ t, u @ n
    speed = np.hypot(*(v + u * p["dt"]))
    r_eff = max(p["r_min"], s**2 / (9.81 * math.tan(p["bank_max"])))
    return max(0.0, p["v_min"] - speed, speed - p["v_max"], p["ux"][0] - a_t, a_t - p["ux"][1],
               p["uy"][0] - a_n, a_n - p["uy"][1], abs(a_n) - s**2 / r_eff)


def test_minmax_opti_answer_is_feasible_and_its_cost_is_the_true_worst_case(tmp_path, capsys):
    code, out, err = _run(tmp_path, capsys, "minmax", MINMAX)
    assert code == 0 and err == ""
    ans = json.loads(out)
    assert {"u", "cost", "success", "status", "iterations", "solve_time", "theta", "solver"} <= set(ans)
    assert ans["success"] is True and ans["solver"] == "opti" and len(ans["u"]) == 2
    u = np.array(ans["u"])
    assert uav_violation(u, MINMAX) <= 1e-6
    assert ans["cost"] == pytest.approx(tracker_worst(u, MINMAX), rel=1e-7)
    # The reported theta is where the dense grid attains that maximum.
    dt, c = 2.0, 12.5 * 2.0
    p_a1 = np.array([0.0, 0.0]) + np.array([15.0, 2.0]) * dt
    e = np.array([math.cos(ans["theta"]), math.sin(ans["theta"])])
    p_g1 = np.array([150.0, 80.0]) + c * e
    p_a2 = p_a1 + (np.array([15.0, 2.0]) + u * dt) * dt
    assert np.sum((p_g1 - p_a1) ** 2) + np.sum((p_g1 - p_a2) ** 2) == pytest.approx(ans["cost"], rel=1e-9)


def test_minmax_sampling_is_within_one_percent_of_opti(tmp_path, capsys):
    opti = json.loads(_run(tmp_path, capsys, "minmax", MINMAX)[1])
    code, out, _ = _run(tmp_path, capsys, "minmax", {**MINMAX, "solver": "sampling"})
    ans = json.loads(out)
    assert code == 0 and ans["solver"] == "sampling" and ans["success"] is True
    assert uav_violation(np.array(ans["u"]), MINMAX) <= 1e-6
    assert opti["cost"] <= ans["cost"] * (1 + 1e-9) and ans["cost"] <= 1.01 * opti["cost"]


def test_minmax_three_entries_make_it_3d(tmp_path, capsys):
    doc = {"uav": {"pos": [0.0, 0.0, 500.0], "vel": [15.0, 2.0, 0.0]},
           "target": {"pos": [150.0, 80.0, 50.0], "vel": [8.0, -4.0, 0.0]},
           "params": {"v_min": 10.0, "v_max": 20.0, "ux": [-5.0, 6.0], "uy": [-5.0, 5.0], "uz": [-0.5, 0.5],
                      "v_gmax": 12.5}}
    native = json.loads(_run(tmp_path, capsys, "minmax", doc)[1])
    assert len(native["u"]) == 3 and len(native["direction"]) == 3 and native["success"]
    assert -0.5 - 1e-6 <= native["u"][2] <= 0.5 + 1e-6
    assert native["u"][2] == pytest.approx(-0.5, abs=1e-6)  # the target is 450 m below: dive as fast as allowed
    moving = json.loads(_run(tmp_path, capsys, "minmax", _with(doc, mode="moving_frame"))[1])
    assert moving["frame"] == "moving" and len(moving["u"]) == 3 and "theta" in moving


def test_evader_answer_maximises_the_best_response(tmp_path, capsys):
    code, out, _ = _run(tmp_path, capsys, "evader", EVADER)
    ans = json.loads(out)
    assert code == 0 and ans["success"] and "theta" in ans
    a = np.array(ans["u"])
    dt = 2.0
    c_a = 20.0 * dt  # the UAV's v_max over one step (3.22)
    p_g1 = np.array([150.0, 80.0]) + np.array([8.0, -4.0]) * dt
    p_g2 = p_g1 + (np.array([8.0, -4.0]) + a * dt) * dt
    p_a1 = np.array([0.0, 0.0]) + c_a * E
    best = np.min(np.sum((p_g1 - p_a1) ** 2, axis=1) + np.sum((p_g2 - p_a1) ** 2, axis=1))
    assert ans["cost"] == pytest.approx(best, rel=1e-7)
    assert np.hypot(*(np.array([8.0, -4.0]) + a * dt)) <= 12.5 + 1e-6
    sampling = json.loads(_run(tmp_path, capsys, "evader", {**EVADER, "solver": "sampling"})[1])
    assert sampling["cost"] <= ans["cost"] * (1 + 1e-6) and sampling["cost"] >= 0.99 * ans["cost"]


def test_altitude_answer_respects_the_vertical_box(tmp_path, capsys):
    code, out, _ = _run(tmp_path, capsys, "altitude", ALTITUDE)
    ans = json.loads(out)
    assert code == 0 and ans["success"] and len(ans["u"]) == 1 and len(ans["U"]) == 10 and len(ans["X"]) == 11
    assert -2.0 - 1e-7 <= ans["u"][0] <= 3.0 + 1e-7 and ans["u"][0] > 0  # 250 m below z_d: climb
    assert np.all(np.abs(np.array(ans["X"])[1:, 1]) <= 25.0 * math.tan(0.06) + 1e-6)  # the FPA limit
    relative = json.loads(_run(tmp_path, capsys, "altitude", {**ALTITUDE, "params": {"h_d": 300.0, "h": 20.0}})[1])
    assert relative["u"] == pytest.approx(ans["u"], abs=1e-6)  # the target at z = 0: the same z_d


BAD = [
    ("malformed", '{"uav": {"pos": [0, 0], ', "not valid JSON"),
    ("missing vel", {**MINMAX, "uav": {"pos": [0.0, 0.0]}}, "uav.vel: required key missing"),
    ("missing v_gmax", {**MINMAX, "params": {k: v for k, v in MINMAX["params"].items() if k != "v_gmax"}},
     "params.v_gmax: required key missing"),
    ("NaN literal", json.dumps(MINMAX).replace('"v_min": 10.0', '"v_min": NaN'), "NaN"),
    ("NaN string", _with(MINMAX, v_min="nan"), "params.v_min: must be a finite number"),
    ("v_min > v_max", _with(MINMAX, v_min=25.0), "params.v_min: must be <= v_max"),
    ("box without 0", _with(MINMAX, ux=[1.0, 2.0]), "params.ux: must contain 0"),
    ("lo > hi", _with(MINMAX, uy=[3.0, -3.0]), "params.uy: must satisfy lo <= hi"),
    ("unknown key", _with(MINMAX, v_maxx=3.0), "params.v_maxx: unknown key"),
    ("mixed lengths", {**MINMAX, "target": {"pos": [1.0, 2.0, 3.0], "vel": [0.0, 0.0]}}, "same length"),
    ("bad solver", {**MINMAX, "solver": "magic"}, "solver: must be one of"),
    ("negative dt", _with(MINMAX, dt=-1.0), "params.dt: must be in (0, 100]"),
    ("huge dt", {**_with(MINMAX, dt=1e308), "solver": "sampling"}, "params.dt: must be in (0, 100], got 1e+308"),
    ("huge state", {**MINMAX, "uav": {"pos": [1e308, 0.0], "vel": [15.0, 2.0]}},
     "uav.pos: every entry must lie in [-1e+07, 1e+07]"),
    ("huge integer", json.dumps(MINMAX).replace('"v_min": 10.0', '"v_min": 1' + "0" * 400),
     "params.v_min: must be a finite number, got an integer of 401 digits"),
    ("deep nesting", '{"uav": ' + "[" * 100000 + "]" * 100000 + "}", "nested too deeply"),
    ("too large", '{"uav": "' + "x" * (2**20 + 1) + '"}', "larger than 1 MB"),
    ("not UTF-8", b'{"uav": "\xff"}'.decode("latin-1"), "not UTF-8 text"),
]


@pytest.mark.parametrize("doc, message", [b[1:] for b in BAD], ids=[b[0] for b in BAD])
def test_bad_minmax_input_exits_2_with_one_line(tmp_path, capsys, doc, message):
    code, out, err = _run(tmp_path, capsys, "minmax", doc)
    assert code == 2 and out == ""
    assert err.count("\n") == 1 and err.startswith("chase: error: ") and message in err


def test_standard_input_is_read_for_a_dash(tmp_path, capsys, monkeypatch):
    file_code, from_file, _ = _run(tmp_path, capsys, "minmax", MINMAX)
    monkeypatch.setattr("sys.stdin", io.TextIOWrapper(io.BytesIO(json.dumps(MINMAX).encode())))
    assert main(["solve", "minmax", "--input", "-"]) == 0 == file_code
    assert json.loads(capsys.readouterr().out)["u"] == json.loads(from_file)["u"]


def test_a_device_is_not_read(capsys):
    assert main(["solve", "minmax", "--input", "/dev/zero"]) == 2
    assert capsys.readouterr().err == "chase: error: /dev/zero: not a regular file\n"


def test_a_closed_pipe_ends_the_command_quietly(tmp_path):
    """``chase solve ... | head -c1``: no traceback, the status of a process ended by SIGPIPE."""
    path = tmp_path / "input.json"
    path.write_text(json.dumps(MINMAX))
    reader = subprocess.Popen([sys.executable, "-m", "chase", "solve", "minmax", "--input", str(path)],
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    assert reader.stdout is not None and reader.stderr is not None
    reader.stdout.close()  # the reader goes away before the answer is printed
    err = reader.stderr.read().decode()
    assert reader.wait(timeout=120) == 128 + signal.SIGPIPE
    assert "Traceback" not in err and err == "", err


def test_a_plot_onto_a_folder_is_refused_before_solving(tmp_path, capsys):
    (tmp_path / "fig.png").mkdir()
    code, out, err = _run(tmp_path, capsys, "minmax", MINMAX, "--plot", str(tmp_path / "fig.png"))
    assert code == 2 and out == "" and err == f"chase: error: --plot {tmp_path / 'fig.png'}: is a folder; name the " \
                                              "PNG file to write\n"


def test_a_missing_input_file_exits_2(tmp_path, capsys):
    assert main(["solve", "minmax", "--input", str(tmp_path / "none.json")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "cannot read" in err


@pytest.mark.parametrize("solver", ["opti", "sampling"])
def test_infeasible_but_valid_state_returns_the_least_violating_control(tmp_path, capsys, solver):
    """At 40 m/s with v_max = 20 and a -5 m/s^2 brake over 2 s no control is feasible: not an input error.

    IPOPT's restoration phase minimises the total (L1) violation of the scaled
    rows, the sampling reference keeps the sample of least largest (L-inf)
    violation; each is checked in its own sense against a dense grid of u.
    """
    doc = {**MINMAX, "uav": {"pos": [0.0, 0.0], "vel": [40.0, 0.0]}, "solver": solver}
    code, out, err = _run(tmp_path, capsys, "minmax", doc)
    ans = json.loads(out)
    assert code == 0 and err == "" and ans["success"] is False and ans["violation"] > 1.0
    tracker = build_tracker(TrackerParams(uav=FixedWingParams(dim=2, v_min=10, v_max=20, ux=(-5, 6), uy=(-5, 5),
                                                              r_min=100.0), v_gmax=12.5), solver)
    st = tracker.stage.state(doc["uav"]["pos"], doc["uav"]["vel"], doc["target"]["pos"], doc["target"]["vel"])
    X, Y = np.meshgrid(np.linspace(-15.0, 10.0, 251), np.linspace(-10.0, 10.0, 201))
    grid = np.column_stack([X.ravel(), Y.ravel()])

    def excess(u: np.ndarray) -> np.ndarray:
        return np.maximum(np.asarray(tracker.problem.constraints(np.atleast_2d(u).T, st.p)), 0.0)

    mine, others = excess(np.array(ans["u"])), excess(grid)
    if solver == "opti":
        assert mine.sum() <= others.sum(axis=0).min() + 1e-6
    else:
        assert mine.max() <= others.max(axis=0).min() + 0.05


@pytest.mark.parametrize("problem, doc", [("minmax", MINMAX), ("evader", EVADER)])
def test_plot_writes_the_contour_png(tmp_path, capsys, problem, doc):
    png = tmp_path / "contours.png"
    code, out, _ = _run(tmp_path, capsys, problem, doc, "--plot", str(png))
    assert code == 0 and json.loads(out)["success"]
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 20000


def test_plot_of_the_altitude_problem_is_refused(tmp_path, capsys):
    code, out, err = _run(tmp_path, capsys, "altitude", ALTITUDE, "--plot", str(tmp_path / "x.png"))
    assert code == 2 and out == "" and "--plot" in err and not (tmp_path / "x.png").exists()
