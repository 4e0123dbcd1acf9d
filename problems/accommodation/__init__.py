"""Goswami and Peshkin, "Mechanically implementable accommodation matrices for passive force
control" (IJRR 1999): the dominant-matrix model of the passive hydraulic wrist (``model``),
the nearest implementable accommodation (``inverse_accommodation``) and the
centre-of-accommodation region (Section 4.2, ``accommodation_region``), with the paper's
report tables, figures and claims.

The model's public names are re-exported here: ``is_dominant``, ``is_paramount``,
``damper_values``, ``dominant_basis``, ``basis_coefficients``, ``planar_wrist_jacobian``,
``inverse_accommodation``, ``forward_accommodation``.
"""

from ocsuite.problems.accommodation.model import *  # noqa: F401,F403
