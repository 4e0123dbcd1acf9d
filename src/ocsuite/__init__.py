"""ocsuite: a benchmark suite for optimal-control problems taken from robotics papers.

One import package, in layers; each layer imports only the ones below it (the contract
is checked by import-linter, ``[tool.importlinter]`` in ``pyproject.toml``):

- ``ocsuite.benchmarks`` (``benchmarks/``): the harness: planning and running, reporting,
  comparing over time, and the CLI on top.
- ``ocsuite.problems`` (``problems/``: the problem interface, instance files and one
  package per paper) and ``ocsuite.solvers`` (``solvers/``: the generic backends and
  smoothers), which know nothing of each other.
- the modules of this folder (``src/ocsuite/``): what both sides share:
  :mod:`ocsuite.formulation` (what a problem hands a backend), :mod:`ocsuite.backend` (the
  backend interface), :mod:`ocsuite.registry` (entry points), :mod:`ocsuite.claims`,
  :mod:`ocsuite.document` and :mod:`ocsuite.plotting` (what a problem's report is made of),
  :mod:`ocsuite.cache` and :mod:`ocsuite.errors`.
"""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("ocsuite")
except PackageNotFoundError:  # run from a checkout that is not installed
    __version__ = "0+unknown"
