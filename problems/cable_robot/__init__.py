"""Zhou, Jun and Krovi, "Stiffness modulation exploiting configuration redundancy in mobile
cable robots": the planar elastic cable robot (``model``), single-point stiffness shaping
(Sections II-III, ``stiffness_shaping``) and trajectory-constrained slider planning
(Section IV, ``slider_planning``), with the paper's report tables, figures and claims.

The model's public names are re-exported here: ``CableRobot.from_paper()`` with
``pulleys``, ``extensions``, ``tensions``, ``net_force``, ``stiffness``, ``forward``, and for
many configurations at once ``extensions_batch``, ``net_force_batch``, ``stiffness_batch``,
``forward_batch`` and, along a sampled motion, ``forward_path`` (``forward_continued`` is its
sample-by-sample reference).
"""

from ocsuite.problems.cable_robot.model import *  # noqa: F401,F403
from ocsuite.problems.cable_robot.model import CableRobot  # noqa: F401
