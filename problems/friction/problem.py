"""The paper's problem as the harness sees it (the object the entry point names): the model
and formulations (``impulse_scheduling``) with the claims, report sections and figures, so
that none of those modules imports another in a circle."""

from __future__ import annotations

from pathlib import Path

from ocsuite.problems.base import Problem
from ocsuite.problems.friction import impulse_scheduling as im


class ImpulseScheduling(Problem):
    name = im.NAME
    formulation_version = im.FORMULATION_VERSION
    motion_kind = im.MOTION_KIND
    schema = im.SCHEMA
    instance_files = (im.INSTANCE_FILE,)
    smoke_instance = "step-0.0003"
    package_dir = Path(__file__).resolve().parent
    paper = "van Duin, Cook, Li and Alici"
    expand = staticmethod(im.expand)
    formulations = staticmethod(im.formulations)
    formulation_key = staticmethod(im.formulation_key)
    objective_sense = staticmethod(im.objective_sense)
    build = staticmethod(im.build)
    smooths = "reference"
    tolerances_key = None  # the closed loop is simulated and scored; no tolerance for a profile to scale
    reference_motion = staticmethod(im.reference_motion)
    derive = staticmethod(im.derive)

    formulation_kinds = staticmethod(im.formulation_kinds)

    def data(self, instance, formulation, reference=None):
        return im.data(instance, formulation, reference)

    def verify(self, instance, formulation, x, data=None):
        return im.verify(instance, formulation, x, data)

    def size(self, instance):
        # the integer programs' planning horizon (the optimal-schedule controllers' axis of cost)
        return float({**im.CHOICES, **instance.data["controller"]}["planning_periods"])

    def claims(self):
        from ocsuite.problems.friction.claims import CLAIMS

        return CLAIMS

    def report_blocks(self, frame):
        from ocsuite.document import Heading
        from ocsuite.problems.friction.report import impulse_table

        return [Heading(3, "Controllers"), *impulse_table(frame)]

    def figures(self, frame, run_dir, out_dir):
        from ocsuite.problems.friction.figures import impulse_scheduling

        return impulse_scheduling(frame, run_dir, out_dir)


PROBLEM = ImpulseScheduling()
