"""Metrics and figures of a run whose UAVs fly a JSBSim aircraft (``[uav] model = "jsbsim"``)."""
