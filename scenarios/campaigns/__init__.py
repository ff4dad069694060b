"""Monte Carlo campaigns and comparisons: the task, the runner, the store, the executors and the tables.
"""
