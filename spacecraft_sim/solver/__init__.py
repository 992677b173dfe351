"""Time integration of the spacecraft model: the integrator contract (:mod:`.base`), the
Newmark-beta integrator (:mod:`.newmark`), its step control (:mod:`.step_control`) and the
step loop it runs (:mod:`.compiled`)."""
from spacecraft_sim.solver.base import Integrator, Options, Result, Status  # noqa: F401
from spacecraft_sim.solver.newmark import Newmark, warm_up  # noqa: F401
