# Flexible ANCF panels (6 elements each, the paper's 60 coordinates), ideal revolute joints.
simulator:
  ros__parameters:
    scenario: flexible_ideal
    dt: 0.0002
    panels:
      count: 2
      model: flexible
      elements: 6
    joint_1:
      model: ideal
    joint_2:
      model: ideal
