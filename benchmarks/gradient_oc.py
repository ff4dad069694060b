"""Gradient optimal control (thesis 7.3.2, Algorithm 6) on the canonical NMPC problem, against IPOPT.

The canonical problem of ``benchmarks/README.md`` (``tests/support/canonical_problem.py``: 3D point
mass, exact ZOH, ``dt = 0.1 s``, ``N = 20``, ``|u_i| <= 5 m/s^2``, ``|v| <= 20 m/s``, weights 1, 0.1,
10) in closed loop for ``--steps`` steps. At every state the receding-horizon
:class:`chase.solvers.gradient_oc.GradientOC` (warm started) and the NMPC with IPOPT (its own warm
start, same states) solve the same problem; the plant flies the gradient method's first control.

Printed per solve: iterations (gradient evaluations of the descent), the solving thread's CPU time
(ms; it moves much less with the machine's load than the wall time), failed solves, the largest
first-control difference from IPOPT (m/s^2), the largest planned speed above ``v_max`` (m/s) and,
for scale, IPOPT's median CPU time per solve.
A cold solve from the canonical start is reported as well.

Run ``python benchmarks/gradient_oc.py [--steps 300]`` from the repository root.
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # tests.support, run from anywhere

from chase.models.discretise import zoh_matrices
from chase.ocp.horizon.nmpc import NMPC, NMPCParams
from chase.solvers.gradient_oc import GradientOC
from tests.support.canonical_problem import X0, circle_target

V_MAX = 20.0  # m/s, the canonical speed limit


def timed(solve, *args):
    """``solve(*args)`` and the solving thread's CPU time (s)."""
    start = time.thread_time()
    sol = solve(*args)
    return sol, time.thread_time() - start


def excess(sol) -> float:
    """Largest planned speed above ``V_MAX`` (m/s, 0 when within)."""
    return float(max(0.0, np.linalg.norm(sol.X[1:, 3:], axis=1).max() - V_MAX))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=300, help="closed-loop steps (default 300)")
    steps = parser.parse_args().steps
    F, G = zoh_matrices(3, 0.1)
    cold, cold_cpu = timed(GradientOC().solve, X0, circle_target(0.0))
    ref0 = NMPC(NMPCParams()).solve(X0, circle_target(0.0))
    print(f"cold solve: {cold.iterations} iterations, {1e3 * cold_cpu:.1f} ms CPU, status {cold.status}, "
          f"|du| {np.abs(cold.u - ref0.u).max():.1e}, speed excess {excess(cold):.1e} m/s")
    oc, mpc = GradientOC(), NMPC(NMPCParams())
    x, iters, cpu, ipopt_cpu, du, over, failures = X0.copy(), [], [], [], [], [], 0
    for k in range(steps):
        target = circle_target(0.1 * k)
        sol, t = timed(oc.solve, x, target)
        ref, t_ref = timed(mpc.solve, x, target)
        ipopt_cpu.append(1e3 * t_ref)
        iters.append(sol.iterations)
        cpu.append(1e3 * t)
        du.append(float(np.abs(sol.u - ref.u).max()))
        over.append(excess(sol))
        failures += not sol.success
        x = F @ x + G @ sol.u
    it, ms = np.array(iters), np.array(cpu)
    print(f"closed loop, {steps} steps: iterations median {np.median(it):.0f}, mean {it.mean():.1f}, "
          f"p90 {np.percentile(it, 90):.0f}, max {it.max()}; CPU ms median {np.median(ms):.2f}, "
          f"mean {ms.mean():.2f}, p90 {np.percentile(ms, 90):.2f}, max {ms.max():.1f}; failures {failures}; "
          f"max |du| vs IPOPT {max(du):.1e} (steps above 1e-3: {int(np.sum(np.array(du) > 1e-3))}); "
          f"max speed excess {max(over):.1e} m/s; IPOPT CPU ms median {np.median(ipopt_cpu):.2f}")


if __name__ == "__main__":
    main()
