"""Closed loops, scenario files, campaigns and the report: the experiments of the thesis, run from TOML."""
