"""The generic backend families and the smoothers, one module each.

Each family lists its :class:`~ocsuite.backend.Backend` objects in ``BACKENDS`` and is
registered under the entry-point group ``ocsuite.backends`` (``pyproject.toml``); the
smoothers are registered under ``ocsuite.smoothers``. Nothing imports a family directly:
the harness finds backends by name in :mod:`ocsuite.registry`.
"""

if __name__ != "ocsuite.solvers":  # the folder is a part of ocsuite, not a package of its own
    raise ImportError(f"{__name__}: import ocsuite.solvers instead (install the ocsuite distribution)")
