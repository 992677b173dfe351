"""The kept-structure contact updates (``solver.contact_update: low_rank`` and ``rescale``,
``solver/compiled/low_rank.py``).

* The kernel: banded factors of J_s, Z = J_s^{-1} E and the capacitance system give
  (J_s + E C E^T)^{-1} b; checked against numpy.linalg.solve on random banded matrices
  with a random, a singular and a zero low-rank term, in a permuted ordering.
* The integrator: the converged steps of the low-rank and the rescale paths equal those of
  whole-matrix refactoring within the Newton tolerance, over a short clearance run with contacts
  closing and opening (fixed steps, so that both take the same steps).
"""
import numpy as np
import pytest

from spacecraft_sim.config import load_config
from spacecraft_sim.solver.compiled.banded import band_lu, band_solve, band_solve_many
from spacecraft_sim.solver.compiled.low_rank import (clear_fast, fast_coordinates, low_rank_solve,
                                                     make_low_rank, structure_columns,
                                                     update_capacitance)


def _banded(rng, N, kl, ku):
    A = np.zeros((N, N))
    for i in range(N):
        for j in range(max(0, i - kl), min(N, i + ku + 1)):
            A[i, j] = rng.standard_normal()
        A[i, i] += 3.0 * (kl + ku)        # nonsingular, pivoting still exercised below
    A[0, 0] = 1e-3                         # a small pivot: rows are swapped
    return A


@pytest.mark.parametrize('kind', ['random', 'singular', 'zero'])
def test_woodbury_kernel_equals_a_dense_solve(kind):
    rng = np.random.default_rng(3)
    N, kl, ku, s = 40, 4, 3, 9
    A = _banded(rng, N, kl, ku)
    pos = rng.permutation(N)                     # natural index -> band position
    idx = np.sort(rng.choice(N, s, replace=False))
    C = rng.standard_normal((s, s)) * 5.0
    if kind == 'singular':
        C[:, 2] = 0.0
        C[4] = C[1]
    elif kind == 'zero':
        C[:] = 0.0
    L = make_low_rank(N, idx, pos)
    LU, piv = A.copy(), np.zeros(N, np.int64)
    assert band_lu(LU, kl, ku, piv)
    structure_columns(LU, kl, ku, piv, L)
    L.J[:] = 7.0                                 # garbage outside S x S is not read
    clear_fast(L)
    p = pos[idx]
    L.J[np.ix_(p, p)] += C
    assert update_capacitance(L)
    E = np.zeros((N, s))
    E[p, np.arange(s)] = 1.0
    J = A + E @ C @ E.T
    for _ in range(3):
        b = rng.standard_normal(N)
        x = b.copy()
        band_solve(LU, kl, ku, piv, x)
        low_rank_solve(L, x)
        ref = np.linalg.solve(J, b)
        assert np.max(np.abs(x - ref)) <= 1e-13 * np.max(np.abs(ref))      # observed 2e-14


def test_band_solve_many_equals_a_dense_solve():
    rng = np.random.default_rng(4)
    N, kl, ku = 30, 3, 5
    A = _banded(rng, N, kl, ku)
    LU, piv = A.copy(), np.zeros(N, np.int64)
    assert band_lu(LU, kl, ku, piv)
    B = rng.standard_normal((N, 6))
    X = B.copy()
    band_solve_many(LU, kl, ku, piv, X)
    np.testing.assert_allclose(X, np.linalg.solve(A, B), rtol=0, atol=1e-13 * np.abs(X).max())


def test_fast_coordinates_are_the_contact_and_latch_coordinates():
    from spacecraft_sim.model.spacecraft import SpacecraftModel
    from spacecraft_sim.solver.compiled.arrays import build_arrays
    cfg = load_config('config/flexible_clearance.yaml', {})
    P = build_arrays(SpacecraftModel(cfg))
    S = set(fast_coordinates(P))
    for c in range(P.cl_pos.shape[0]):
        assert set(P.cl_pos[c]) <= S
    # the hub (4 coordinates), the root node positions and slopes of both panels, and
    # panel 1's tip position: 16 of the 60 coordinates
    assert len(S) == 16 and len(S) < P.n // 3


def _run(over, steps, dt):
    from spacecraft_sim.simulation import Simulation
    cfg = load_config('config/flexible_clearance.yaml', {
        'solver.step_control': 'fixed', 'dt': dt, **over})
    sim = Simulation(cfg)
    peak = 0.0
    for k in range(1, steps + 1):
        sim.advance(k * dt)
        peak = max(peak, float(np.max(sim.solver.P.cl_out[:, 0])))
    return sim, peak


@pytest.mark.parametrize('update', ['low_rank', 'rescale'])
def test_kept_structure_steps_equal_refactored_steps_within_the_newton_tolerance(update):
    """800 fixed steps through the first impacts of flexible_clearance, with the structure
    kept (low_rank: Woodbury correction; rescale: recombined at each step) against the
    whole matrix refreshed. Newton stops within tol (1 + |q|) of the exact step, so any two
    Newton variants differ by a few tol here (full Newton against the shipped modified
    Newton: 3.3 tol; the low-rank path: 5.1)."""
    steps, dt = 800, 2.5e-5
    ref, peak_ref = _run({'solver.contact_update': 'refactor'}, steps, dt)
    low, peak = _run({'solver.contact_update': update, 'solver.jacobian_reuse': 20}, steps, dt)
    full, _ = _run({'solver.jacobian_reuse': 0}, steps, dt)
    st = low.stats()
    assert st['steps'] == ref.stats()['steps'] == steps
    # the path ran: low_rank updates at every step, rescale while something is in contact
    assert st['contact_updates'] >= (steps if update == 'low_rank' else 5)
    assert sum(st[k] for k in st if k.startswith('refresh_')) < ref.stats()['factorizations'] / 5
    assert ref.stats()['contact_updates'] == 0
    assert peak > 10.0 and peak_ref > 10.0                    # through contact
    impacts = low.solver.P.cl_out[:, 2]
    assert np.all(impacts == ref.solver.P.cl_out[:, 2]) and impacts.sum() >= 3
    tol = ref.solver.options.tolerance * (1.0 + np.max(np.abs(ref.solver.q)))
    dq = np.max(np.abs(low.solver.q - ref.solver.q))
    dq_full = np.max(np.abs(full.solver.q - ref.solver.q))
    assert dq <= 15.0 * tol and dq <= 3.0 * dq_full, (dq / tol, dq_full / tol)
    dv = np.max(np.abs(low.solver.v - ref.solver.v))
    assert dv <= 15.0 * tol / dt
