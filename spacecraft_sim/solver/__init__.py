"""Time integration: the Newmark-beta integrator, its step control and the compiled
step loop."""
