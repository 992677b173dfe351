# The paper's clearance-size x material x control studies as one grid (Figs. 16-23):
# flexible ANCF panels, both joints clearance joints, on the studies' flexible_clearance
# scenario (the 0.2 mm steel-brass point without control is that run; the studies change one
# factor at a time from it, the grid crosses them: 3 x 3 x 2 = 18 runs of 24 s).
#   python -m spacecraft_sim campaign config/campaigns/paper_grid.yaml --out build/paper_grid
#   python -m spacecraft_sim campaign-report build/paper_grid
# bench/campaign_grid_check.py compares its rows with docs/results/results.md.
# Every run carries the studies' one solver block (spacecraft_sim/studies/catalog.py, SOLVER).
campaign:
  name: paper_grid
  base: flexible_clearance
  set:
    dt: 2.0e-4
    solver.jacobian_reuse: 0
    solver.tolerance: 1.0e-10
    solver.error_tolerance: 1.0e-7
  duration: 24.0
  dispersions:
    clearance:                 # radial clearance c of both joints (R_j = 10 mm fixed)
      dist: grid
      keys: [joint_1.clearance, joint_2.clearance]
      values: [5.0e-5, 2.0e-4, 5.0e-4]
    material:                  # journal / bearing materials of both joints
      dist: grid
      keys: [joint_1.journal_material, joint_1.bearing_material,
             joint_2.journal_material, joint_2.bearing_material]
      values: [[steel, brass, steel, brass], [steel, steel, steel, steel],
               [aluminium, aluminium, aluminium, aluminium]]
    control.mode:              # in-model PD attitude control (Sec. 6) off / on
      dist: grid
      values: [none, pd]
