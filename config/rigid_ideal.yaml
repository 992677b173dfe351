# Reference scenario (shared/model-spec.md): rigid NCF panels, ideal revolute joints.
simulator:
  ros__parameters:
    scenario: rigid_ideal
    dt: 0.0002
    panels:
      count: 2
      model: rigid
    joint_1:
      model: ideal
    joint_2:
      model: ideal
