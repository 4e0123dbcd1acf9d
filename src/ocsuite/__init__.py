"""ocsuite: a benchmark suite for optimal-control problems taken from robotics papers.

One import package. Its parts live in the repository's top-level folders:
``ocsuite.problems`` (``problems/``: the paper packages and the problem interface),
``ocsuite.solvers`` (``solvers/``: the generic backends and smoothers) and
``ocsuite.benchmarks`` (``benchmarks/``: the harness, suites and benchmark scripts).
"""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("ocsuite")
except PackageNotFoundError:  # run from a checkout that is not installed
    __version__ = "0+unknown"
