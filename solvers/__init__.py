"""Solvers that are not an Opti backend: the sampling reference, gradient OC, OSQP sequential QPs, safety, driver."""
