"""The joint materials: Young's modulus E [Pa] and Poisson's ratio nu of each material a
clearance joint's journal or bearing can be made of (model-spec "Joints"). They enter the
contact stiffness of Eq. 41 through s_k = (1 - nu_k^2) / (pi E_k).

The schema's material choices (``joint_<i>.journal_material``, ``joint_<i>.bearing_material``)
are the keys of this table.
"""
from __future__ import annotations

#: name -> (E [Pa], nu [-])
MATERIALS: dict[str, tuple[float, float]] = {
    'steel': (207e9, 0.30),
    'brass': (105e9, 0.34),
    'aluminium': (72e9, 0.33),
}
