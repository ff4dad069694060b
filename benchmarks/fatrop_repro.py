"""Minimal reproducer of the fatrop gap on the canonical NMPC (docs/deviations.md, "fatrop").

fatrop 1.1.8 (CasADi 3.8.2) stalls on a two-stage QP taken from step 15 of the
canonical loop: one active input bound ``u_x <= 50`` at stage 0 and one active
linear state constraint (the tangent of ``|v| <= 20``) at stage 1. IPOPT solves
it in 8 iterations; fatrop reports failure after 28, its inertia-correction
regularisation growing like 1/mu. With either constraint dropped
(``python benchmarks/fatrop_repro.py nobound`` or ``nostate``) fatrop converges.
"""
import sys

import casadi as ca
import numpy as np


def main(argv: list[str]) -> None:
    dt = 0.1
    F = np.block([[np.eye(3), dt * np.eye(3)], [np.zeros((3, 3)), np.eye(3)]])
    G = np.vstack([0.5 * dt**2 * np.eye(3), dt * np.eye(3)])
    x0 = np.array([94.375, -29.4022087, 5.625, -7.5, 16.955825, 7.5])  # |v0| = 20
    r = np.array([[59.326265, 8.966288, 30.0], [59.236602, 9.559551, 30.0], [59.146939, 10.152813, 30.0]])
    a = np.array([-0.4, 0.8246211, 0.4])
    a /= np.linalg.norm(a)  # the tangent plane of |v| <= 20 at the optimum
    X = [ca.MX.sym(f"x{k}", 6) for k in range(3)]
    U = [ca.MX.sym(f"u{k}", 3) for k in range(2)]
    g, lb, ub = [], [], []

    def add(e, lo, hi):
        g.append(e)
        lb.append(lo)
        ub.append(hi)

    # fatrop's structure detection: stage by stage, the dynamics first
    add(X[1] - (F @ X[0] + G @ U[0]), [0] * 6, [0] * 6)
    add(X[0], list(x0), list(x0))
    if "nobound" not in argv:
        add(U[0][0], [-50], [50])
    add(X[2] - (F @ X[1] + G @ U[1]), [0] * 6, [0] * 6)
    if "nostate" not in argv:
        add(ca.dot(a, X[1][3:]), [-ca.inf], [20])
    f = sum(0.1 * ca.sumsqr(X[k][:3] - r[k]) + 0.01 * ca.sumsqr(U[k]) for k in range(2)) \
        + 10 * ca.sumsqr(X[2][:3] - r[2])
    nlp = {"x": ca.vertcat(X[0], U[0], X[1], U[1], X[2]), "f": f, "g": ca.vertcat(*g)}
    lbg, ubg = np.concatenate(lb), np.concatenate(ub)
    for name, opts in [("ipopt", {"ipopt.print_level": 0, "ipopt.sb": "yes"}),
                       ("fatrop", {"structure_detection": "auto", "equality": list(lbg == ubg),
                                   "fatrop.print_level": 0})]:
        solver = ca.nlpsol("s", name, nlp, {"print_time": False, **opts})
        sol = solver(x0=0, lbg=lbg, ubg=ubg)
        stats = solver.stats()
        print(f"{name:7s} success={stats['success']} iterations={stats['iter_count']} "
              f"u0={np.round(sol['x'].full().ravel()[6:9], 6)}")


if __name__ == "__main__":
    main(sys.argv[1:])
