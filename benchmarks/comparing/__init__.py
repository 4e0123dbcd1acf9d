"""Comparing over time: a run against a baseline (compare) and the history of runs with its steps."""
