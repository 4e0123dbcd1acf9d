"""van Duin, Cook, Li and Alici, "A modified impulse controller for improved accuracy of
robots with friction": the LuGre friction plant (``lugre``), the PID + impulse control
task (``impulse_scheduling``) and the paper's controllers, registered as backends
(``controllers``), with the paper's report tables, figures and claims.

The model's public names are re-exported here: ``LuGreParams.from_paper()``,
``pulse_displacement(width_s, height, params=None)``.
"""

from ocsuite.problems.friction.lugre import *  # noqa: F401,F403
from ocsuite.problems.friction.lugre import LuGreParams, pulse_displacement  # noqa: F401
