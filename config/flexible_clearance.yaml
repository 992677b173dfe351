# Reference scenario flexible_clearance, the paper's main model (shared/model-spec.md):
# flexible ANCF panels (6 elements each), both joints revolute clearance joints, radial
# clearance 0.2 mm (R_j = 10.0 mm, R_b = 10.2 mm), steel journal in brass bearing (K from
# Eq. 41 = 7.43e10 N/m^1.5), C_e = 0.9, c_f = 0.01.
# dt is the largest step; the error-controlled stepping (solver.step_control) refines it
# through impacts.
simulator:
  ros__parameters:
    scenario: flexible_clearance
    dt: 0.0002
    # modified Newton: the iteration matrix is refreshed at most every 2 steps and whenever
    # a contact opens or closes; Newton stops at |dx| <= 1e-9 (1 + |q|) m, 50 times below
    # the 1e-7 m error tolerance of the step control
    solver:
      jacobian_reuse: 2
      tolerance: 1.0e-9
    panels:
      count: 2
      model: flexible
      elements: 6
    joint_1:
      model: clearance
      clearance: 0.0002
      journal_radius: 0.01
      journal_material: steel
      bearing_material: brass
      contact_stiffness: 0.0
      restitution: 0.9
      friction: 0.01
      v0: 0.0001
      v1: 0.001
    joint_2:
      model: clearance
      clearance: 0.0002
      journal_radius: 0.01
      journal_material: steel
      bearing_material: brass
      contact_stiffness: 0.0
      restitution: 0.9
      friction: 0.01
      v0: 0.0001
      v1: 0.001
