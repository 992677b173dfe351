"""Time integration: the Newmark-beta integrator, its step control and the compiled
step loop."""
from spacecraft_sim.solver.fast import warm_up  # noqa: F401
