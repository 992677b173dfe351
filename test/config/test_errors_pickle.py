"""The package's errors cross process boundaries (process pools, Dask workers) intact."""
import pickle

from spacecraft_sim.errors import ConfigError, SolverError


def test_solver_error_pickles_with_its_time_and_message():
    e = pickle.loads(pickle.dumps(SolverError('solver failed at t = 1.5 s: non-finite state', 1.5)))
    assert isinstance(e, SolverError) and e.t == 1.5
    assert str(e) == 'solver failed at t = 1.5 s: non-finite state'


def test_config_error_pickles():
    e = pickle.loads(pickle.dumps(ConfigError("dt = -1 is below its minimum 0")))
    assert str(e) == "dt = -1 is below its minimum 0"
