"""The paper's two problems as the harness sees them (the objects the entry points name):
each joins its model and formulations (``stiffness_shaping``, ``slider_planning``) with its
claims, report sections and figures, so that none of those modules imports another in a
circle."""

from __future__ import annotations

from pathlib import Path

from ocsuite.problems.base import Problem
from ocsuite.problems.cable_robot import slider_planning as sp
from ocsuite.problems.cable_robot import stiffness_shaping as ss


class StiffnessShaping(Problem):
    name = ss.NAME
    formulation_version = ss.FORMULATION_VERSION
    motion_kind = ss.MOTION_KIND
    schema = ss.SCHEMA
    instance_files = ("stiffness_shaping.toml", "directional_map.toml")
    smoke_instance = "centre-max-stiffness-full"
    package_dir = Path(__file__).resolve().parent
    paper = "Zhou, Jun and Krovi, Sections II-III"
    expand = staticmethod(ss.expand)
    formulations = staticmethod(ss.formulations)
    formulation_key = staticmethod(ss.formulation_key)
    objective_sense = staticmethod(ss.objective_sense)
    build = staticmethod(ss.build)
    motion = staticmethod(ss.motion)
    score_motion = staticmethod(ss.score_motion)

    formulation_kinds = staticmethod(ss.formulation_kinds)

    def data(self, instance, formulation, reference=None):
        return ss.data(instance, formulation)

    def verify(self, instance, formulation, x, data=None):
        return ss.verify(instance, formulation, x)

    def claims(self):
        from ocsuite.problems.cable_robot.claims import STIFFNESS_CLAIMS

        return STIFFNESS_CLAIMS

    def report_blocks(self, frame):
        from ocsuite.document import Heading
        from ocsuite.problems.cable_robot.report import directional_map_table

        table = directional_map_table(frame)
        return [Heading(3, "Directional stiffness: reachability map (eq. 9)"), *table] if table else []


STIFFNESS_SHAPING = StiffnessShaping()


class SliderPlanning(Problem):
    name = sp.NAME
    formulation_version = sp.FORMULATION_VERSION
    motion_kind = sp.MOTION_KIND
    schema = sp.SCHEMA
    instance_files = ("slider_planning.toml",)
    smoke_instance = "circle-36"
    package_dir = Path(__file__).resolve().parent
    paper = "Zhou, Jun and Krovi, Section IV"
    expand = staticmethod(sp.expand)
    formulations = staticmethod(sp.formulations)
    formulation_key = staticmethod(sp.formulation_key)
    objective_sense = staticmethod(sp.objective_sense)
    build = staticmethod(sp.build)
    motion = staticmethod(sp.motion)
    score_motion = staticmethod(sp.score_motion)
    derive = staticmethod(sp.derive)

    formulation_kinds = staticmethod(sp.formulation_kinds)

    def data(self, instance, formulation, reference=None):
        return sp.data(instance, formulation)

    def verify(self, instance, formulation, x, data=None):
        return sp.verify(instance, formulation, x)

    def size(self, instance):
        return float(instance.data["point_count"])  # the path's points: the transcription's stages

    def claims(self):
        from ocsuite.problems.cable_robot.claims import PLANNING_CLAIMS

        return PLANNING_CLAIMS

    def report_blocks(self, frame):
        from ocsuite.document import Heading
        from ocsuite.problems.cable_robot.report import slider_planning_table

        return [Heading(3, "Paths"), *slider_planning_table(frame)]

    def figures(self, frame, run_dir, out_dir):
        from ocsuite.problems.cable_robot.figures import slider_planning

        return slider_planning(frame, run_dir, out_dir)


SLIDER_PLANNING = SliderPlanning()
