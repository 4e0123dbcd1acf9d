"""Model experiments of van Duin et al.: the paper step under another configuration, solved
by the paper's controllers in this process and scored by the problem's verification.

The claims' sensitivity rows (one unprinted choice changed at a time), their cause
experiments (a model variant that removes a stated cause) and the paper-implied fit
(:mod:`ocsuite.problems.friction.fit`) all go through :func:`paper_step`, which makes
the rows a run would make for the ``paper-step`` instance of the bundled file with the
given overrides. Each result is cached by its arguments and the package's code.
"""

from __future__ import annotations

import dataclasses

import pandas as pd

from ocsuite.cache import cached
from ocsuite.problems.friction import impulse_scheduling as im

RULES = ("pid-impulse", "dead-zone-only", "limit-cycle-offset")
PAPER_STEP = "paper-step"


def bundled(name: str = PAPER_STEP) -> im.Instance:
    from ocsuite.problems.instances import bundled_file, load_instance_file

    return next(i for i in load_instance_file(bundled_file(im.INSTANCE_FILE)) if i.name == name)


def rows_for(instances: list[im.Instance], controllers: tuple[str, ...] = RULES) -> pd.DataFrame:
    """The rows a run makes for ``instances`` with the rule controllers (then ``derive``)."""
    from ocsuite.problems.friction.controllers import BACKENDS

    backends = {b.name: b for b in BACKENDS}
    rows = []
    for instance in instances:
        data = im.data(instance, "closed-loop")
        for name in controllers:
            result = backends[name].build(im.build(instance, "closed-loop"), "default").solve(data)
            check = im.verify(instance, "closed-loop", result.x, data)
            rows.append({"problem": im.NAME, "instance": instance.name, "backend": name, "formulation": "closed-loop",
                         "smoother": "none", "settings": "default", "repeat": 0, "verified": check.verified,
                         "success": check.verified, "status": "optimal",
                         **{f"metric_{k}": v for k, v in check.metrics.items()}})
    return im.derive(pd.DataFrame(rows))


def variant(instance: im.Instance, controller: dict | None = None, plant: dict | None = None,
            step: float | None = None, horizon_s: float | None = None) -> im.Instance:
    """``instance`` with controller and plant keys replaced (the plant for the controllers'
    design too: a model variant, not a perturbation they do not know of)."""
    data = dict(instance.data)
    if controller:
        data["controller"] = {**data["controller"], **controller}
    if plant:
        data["plant"] = {**data["plant"], **plant}
        data["nominal_plant"] = {**data["nominal_plant"], **plant}
    if step is not None:
        data["step"] = float(step)
    if horizon_s is not None:
        data["horizon_s"] = float(horizon_s)
    return dataclasses.replace(instance, data=data)


@cached  # a few closed loops per configuration, the same for every report
def paper_step(controller: tuple = (), plant: tuple = (), step: float | None = None, horizon_s: float | None = None,
               base: str = PAPER_STEP) -> pd.DataFrame:
    """The rows of ``base`` (named ``paper-step``, as the claims read them) with the overrides
    (``controller`` and ``plant`` as sorted item tuples); an empty frame where the
    configuration has fewer than two plastic widths."""
    instance = variant(bundled(base), dict(controller), dict(plant), step, horizon_s)
    instance = dataclasses.replace(instance, name=PAPER_STEP)
    try:
        return rows_for([instance])
    except ValueError:  # fewer than two plastic widths: no table to build the bounds from
        return pd.DataFrame()
