"""A problem distribution the tests install by putting a dist-info beside this folder on
the path (``tests/test_plugin_problems.py``): the point of a disc nearest to a target,
min |x - t|^2 subject to |x|^2 <= r^2, checked in closed form, with one claim; and a twin
whose verification raises. Neither is in any bundled suite."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ocsuite.claims import Claim, fmt, rows_of
from ocsuite.formulation import NLP, NLPData, Verification
from ocsuite.problems.base import Problem
from ocsuite.problems.instances import Instance, file_schema

_point = {"type": "array", "items": {"type": "number"}, "minItems": 2, "maxItems": 2}
VERIFY_ERROR = "verification failed on purpose\nits second line"


def _largest_error(frame):
    rows = rows_of(frame, "test_disc", "*")
    if not len(rows):
        return None
    error = float(rows["metric_error_to_closed_form"].max())
    return fmt(error), error <= 1e-6


class Disc(Problem):
    name = "test_disc"
    formulation_version = 1
    motion_kind = "none"
    schema = file_schema("test_disc", {"name": {"type": "string", "minLength": 1}, "target": _point,
                                       "radius": {"type": "number", "exclusiveMinimum": 0}})
    instance_files = ("test_disc.toml",)
    package_dir = Path(__file__).resolve().parent
    paper = "the tests' own"
    tolerances_key = None

    def expand(self, doc: dict, source: str) -> list[Instance]:
        return [Instance(self.name, raw["name"], dict(raw), source) for raw in doc["instance"]]

    def formulations(self, instance: Instance) -> tuple[str, ...]:
        return ("disc",)

    def formulation_kinds(self, formulation: str) -> frozenset[str]:
        return frozenset({"nlp"})

    def formulation_key(self, instance: Instance, formulation: str) -> str:
        return f"{self.name}:{formulation}"

    def objective_sense(self, instance: Instance) -> str:
        return "min"

    def build(self, instance: Instance, formulation: str) -> NLP:
        import casadi as ca

        x, p = ca.SX.sym("x", 2), ca.SX.sym("p", 3)
        return NLP(key=self.formulation_key(instance, formulation), x=x, p=p,
                   f=ca.sumsqr(x - p[:2]), g=ca.sumsqr(x) - p[2] ** 2,
                   lbx=np.full(2, -np.inf), ubx=np.full(2, np.inf), lbg=np.array([-np.inf]), ubg=np.array([0.0]))

    def data(self, instance: Instance, formulation: str, reference=None) -> NLPData:
        d = instance.data
        return NLPData(p=np.array([*d["target"], d["radius"]], dtype=float), x0=np.zeros(2))

    def verify(self, instance: Instance, formulation: str, x, data=None) -> Verification:
        target, radius = np.asarray(instance.data["target"], dtype=float), float(instance.data["radius"])
        norm = float(np.linalg.norm(target))
        exact = target if norm <= radius else radius * target / norm
        error = float(np.linalg.norm(np.asarray(x, dtype=float) - exact))
        violation = max(0.0, float(np.linalg.norm(x)) - radius)
        return Verification(verified=error <= 1e-6 and violation <= 1e-7, objective=float(np.sum((x - target) ** 2)),
                            primal_residual=violation, metrics={"error_to_closed_form": error})

    def claims(self) -> list[Claim]:
        return [Claim(key="test-disc-closed-form", paper="the tests", statement="every answer is the closed form's",
                      paper_value="0", rule="largest error at most 1e-6", check=_largest_error)]


class RaisingDisc(Disc):
    """The same problem, whose verification raises."""

    name = "test_disc_raising"
    schema = file_schema("test_disc_raising", Disc.schema["properties"]["instance"]["items"]["properties"])
    instance_files = ("test_disc_raising.toml",)

    def verify(self, instance: Instance, formulation: str, x, data=None) -> Verification:
        raise RuntimeError(VERIFY_ERROR)

    def claims(self) -> list[Claim]:
        return []


DISC = Disc()
RAISING_DISC = RaisingDisc()
