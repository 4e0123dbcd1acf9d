"""An example distribution for ocsuite: the Bryson-Denham problem
(:mod:`ocsuite_bryson_denham.problem`) and a backend family of its own
(:mod:`ocsuite_bryson_denham.backend`), registered through the entry-point groups
``ocsuite.problems`` and ``ocsuite.backends`` of its ``pyproject.toml``."""
