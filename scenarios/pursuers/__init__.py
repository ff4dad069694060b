"""The UAVs' controllers in the closed loop: min-max, cooperative, horizon (NMPC, gradient, sampling) and baselines.
"""
