"""Scenario files: the TOML schema, the registry of names, overrides, and building a closed loop from a scenario.
"""
