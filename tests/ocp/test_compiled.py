"""CompiledOpti: same answer as Opti, warm starts pay off, failures never raise."""
from __future__ import annotations

from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from chase.ocp.nlp.backend import Backend, as_backend, solver_options
from chase.ocp.nlp.codegen import cache_dir, compiled_library, structure_key
from chase.ocp.nlp.compiled import CompiledOpti, configure


def _rosenbrock_chain(n: int = 6):
    """A nonconvex parametric NLP: chained Rosenbrock pulled toward ``target``, inside a ball.

    Declared with the parameters in the opposite order to the one passed to
    CompiledOpti, so the parameter permutation is exercised.
    """
    opti = ca.Opti()
    radius = opti.parameter()
    target = opti.parameter(n)
    x = opti.variable(n)
    y = opti.variable(2, 2)
    cost = sum(100 * (x[i + 1] - x[i] ** 2) ** 2 + (1 - x[i]) ** 2 for i in range(n - 1))
    opti.minimize(cost + ca.sumsqr(x - target) + ca.sumsqr(y - 1))
    opti.subject_to(ca.sumsqr(x) <= radius**2)
    opti.subject_to(x[0] + y[0, 1] == 0.5)
    opti.set_initial(x, 0.1)
    return opti, (target, radius), (x, y)


def test_matches_opti_solve():
    opti, (target, radius), (x, y) = _rosenbrock_chain()
    compiled = CompiledOpti(opti, [target, radius], [x, y], [x, ca.trace(y)])
    values = [np.linspace(-0.5, 0.5, 6), 1.5]
    raw = compiled.solve(values)

    configure(opti, "ipopt")
    opti.set_value(target, values[0])
    opti.set_value(radius, values[1])
    ref = opti.solve()
    assert raw.success and raw.status == "Solve_Succeeded"
    np.testing.assert_allclose(raw.outputs[0].ravel(), ref.value(x), atol=1e-7)
    assert raw.outputs[1].shape == (1, 1)
    np.testing.assert_allclose(raw.cost, ref.value(opti.f), rtol=1e-9)
    assert raw.iterations > 0 and raw.solve_time > 0


def test_pack_unpack_roundtrip():
    opti, (target, radius), (x, y) = _rosenbrock_chain()
    compiled = CompiledOpti(opti, [target, radius], [y, x], [x])
    yv, xv = np.array([[1.0, 2.0], [3.0, 4.0]]), np.arange(6.0)
    flat = compiled.pack([yv, xv])
    back = compiled.unpack(flat)
    np.testing.assert_array_equal(back[0], yv)
    np.testing.assert_array_equal(back[1].ravel(), xv)
    # opti.x is in declaration order: x first, then y column-major
    np.testing.assert_array_equal(flat, np.r_[xv, yv.ravel(order="F")])


def test_warm_start_needs_fewer_iterations():
    opti, (target, radius), (x, y) = _rosenbrock_chain()
    compiled = CompiledOpti(opti, [target, radius], [x, y], [x])
    sequence = [[np.linspace(-0.5, 0.5, 6) + 0.01 * k, 1.5] for k in range(8)]
    cold = [compiled.solve(v) for v in sequence]
    warm, prev = [], None
    for v in sequence:
        raw = compiled.solve(v, None if prev is None else prev.x, None if prev is None else prev.lam_g)
        warm.append(raw)
        prev = raw
    assert all(r.success for r in cold + warm)
    for c, w in zip(cold, warm):
        np.testing.assert_allclose(w.x, c.x, atol=1e-6)
    assert sum(r.iterations for r in warm) < sum(r.iterations for r in cold)


@pytest.mark.parametrize("backend", [Backend(max_iter=1), Backend(max_cpu_time=1e-9),
                                     Backend(name="sqpmethod", max_iter=1)])
def test_iteration_or_time_limit_returns_failure(backend):
    opti, (target, radius), (x, y) = _rosenbrock_chain()
    compiled = CompiledOpti(opti, [target, radius], [x, y], [x], backend)
    raw = compiled.solve([np.full(6, 3.0), 1.0])
    assert not raw.success
    assert raw.x.shape == (10,) and raw.lam_g.shape == (2,)
    assert np.all(np.isfinite(raw.x))


def test_infeasible_parameters_return_failure():
    opti, (target, radius), (x, y) = _rosenbrock_chain()
    opti.subject_to(x[0] >= radius + 1)  # outside the ball of the same radius
    compiled = CompiledOpti(opti, [target, radius], [x, y], [x])
    raw = compiled.solve([np.zeros(6), 1.0])
    assert not raw.success
    assert "Infeasible" in raw.status


@pytest.mark.parametrize("backend", ["ipopt", "sqpmethod"])
def test_nan_parameters_return_failure(backend):
    opti, (target, radius), (x, y) = _rosenbrock_chain()
    raw = CompiledOpti(opti, [target, radius], [x, y], [x], backend).solve([np.full(6, np.nan), 1.0])
    assert not raw.success and raw.x.shape == (10,)


def test_problem_without_parameters():
    opti = ca.Opti()
    z = opti.variable(2)
    opti.minimize(ca.sumsqr(z - ca.DM([1.0, -2.0])))
    raw = CompiledOpti(opti, [], [z], [z]).solve([])
    assert raw.success
    np.testing.assert_allclose(raw.outputs[0].ravel(), [1.0, -2.0], atol=1e-8)


def test_rejects_incomplete_symbol_lists():
    opti, (target, radius), (x, y) = _rosenbrock_chain()
    with pytest.raises(ValueError, match="parameters"):
        CompiledOpti(opti, [target], [x, y], [x])
    with pytest.raises(ValueError, match="decision"):
        CompiledOpti(opti, [target, radius], [x], [x])
    compiled = CompiledOpti(opti, [target, radius], [x, y], [x])
    with pytest.raises(ValueError, match=r"parameters\[0\]"):
        compiled.solve([np.zeros(5), 1.0])


@pytest.mark.parametrize("kwargs, match", [
    ({"name": "snopt"}, "backend.name"),
    ({"qpsol": "gurobi"}, "backend.qpsol"),
    ({"max_iter": 0}, "backend.max_iter"),
    ({"max_cpu_time": 0.0}, "backend.max_cpu_time"),
    ({"tol": -1.0}, "backend.tol"),
    ({"options": 3}, "backend.options"),
])
def test_backend_validation(kwargs, match):
    with pytest.raises(ValueError, match=match) as err:
        Backend(**kwargs)
    assert "\n" not in str(err.value)


def test_backend_from_name_and_hashable():
    assert as_backend("sqpmethod:hpipm") == Backend(name="sqpmethod", qpsol="hpipm")
    assert hash(Backend(options={"ipopt.mu_init": 1e-3})) == hash(Backend())
    with pytest.raises(ValueError, match="backend"):
        as_backend(3)


def test_configure_sets_a_quiet_opti_solver(capfd):
    opti, (target, radius), (x, y) = _rosenbrock_chain()
    configure(opti, Backend("sqpmethod", "qrqp"))
    opti.set_value(target, np.zeros(6))
    opti.set_value(radius, 2.0)
    sol = opti.solve()
    assert opti.stats()["success"]
    assert np.all(np.isfinite(sol.value(x)))
    assert capfd.readouterr().out == ""


def test_extra_options_merged_last():
    name, opts = solver_options(Backend(options={"ipopt.max_iter": 7, "ipopt.mu_init": 1e-3}))
    assert name == "ipopt" and opts["ipopt.max_iter"] == 7 and opts["ipopt.mu_init"] == 1e-3
    assert opts["ipopt.print_level"] == 0 and opts["ipopt.sb"] == "yes" and opts["print_time"] is False


# -- C code generation with the compiled-library cache (chase.ocp.nlp.codegen) --------------------------------
@pytest.mark.parametrize("backend", ["ipopt", "sqpmethod:qrqp"])
def test_codegen_matches_uncompiled_and_second_build_hits_cache(tmp_path, backend):
    values = [np.linspace(-0.5, 0.5, 6), 1.5]
    opti, (target, radius), (x, y) = _rosenbrock_chain()
    plain = CompiledOpti(opti, [target, radius], [x, y], [x], backend).solve(values)
    compiled = CompiledOpti(opti, [target, radius], [x, y], [x], backend, codegen=True, cache=tmp_path)
    raw = compiled.solve(values)
    assert plain.success and raw.success
    np.testing.assert_allclose(raw.x, plain.x, atol=1e-8)
    np.testing.assert_allclose(raw.cost, plain.cost, rtol=1e-10)
    assert compiled.library.parent == tmp_path and list(tmp_path.glob("*.so")) == [compiled.library]
    built = compiled.library.stat().st_mtime_ns

    # the same structure declared again (new Opti, new symbol names): same library, not recompiled
    opti2, (target2, radius2), (x2, y2) = _rosenbrock_chain()
    again = CompiledOpti(opti2, [target2, radius2], [x2, y2], [x2], backend, codegen=True, cache=tmp_path)
    assert again.library == compiled.library and again.library.stat().st_mtime_ns == built
    np.testing.assert_allclose(again.solve(values).x, plain.x, atol=1e-8)
    nlp = {"x": opti2.x, "p": opti2.p, "f": opti2.f, "g": opti2.g}
    name, opts = solver_options(backend)
    assert compiled_library(nlp, name, opts, tmp_path) == (compiled.library, False)


def test_codegen_key_follows_structure():
    opti, *_ = _rosenbrock_chain(6)
    other, *_ = _rosenbrock_chain(5)
    nlp = lambda o: {"x": o.x, "p": o.p, "f": o.f, "g": o.g}  # noqa: E731
    name, opts = solver_options("ipopt")
    key = structure_key(nlp(opti), name, opts)
    assert key == structure_key(nlp(_rosenbrock_chain(6)[0]), name, opts)
    assert key != structure_key(nlp(other), name, opts)
    assert key != structure_key(nlp(opti), *solver_options("sqpmethod"))
    # IPOPT's own options (cold versus warm start) do not change the generated functions
    assert key == structure_key(nlp(opti), *solver_options("ipopt", warm_start=True))


def test_codegen_cache_folder_and_fatrop_rejected(monkeypatch, tmp_path):
    monkeypatch.setenv("CHASE_CACHE_DIR", str(tmp_path / "c"))
    assert cache_dir() == tmp_path / "c"
    monkeypatch.delenv("CHASE_CACHE_DIR")
    assert cache_dir() == Path.home() / ".cache" / "chase"
    opti, (target, radius), (x, y) = _rosenbrock_chain()
    with pytest.raises(ValueError, match="codegen"):
        CompiledOpti(opti, [target, radius], [x, y], [x], "fatrop", codegen=True, cache=tmp_path)
