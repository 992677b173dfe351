"""Banded LU with partial pivoting, for the iteration matrix in the reverse Cuthill-McKee
ordering of :func:`spacecraft_sim.solver.compiled.arrays.band_ordering` (lower and upper
band widths kl, ku; kl = ku = N - 1 is a dense LU). LAPACK's dgbtf2/dgbtrs scheme on dense
storage: row swaps within the band, fill-in up to kl + ku above the diagonal."""
from __future__ import annotations

import numpy as np

from spacecraft_sim.jit import jit


@jit
def band_lu(A, kl, ku, piv):
    """In-place LU with partial pivoting of a band matrix held in dense storage (gbtf2 style:
    row swaps applied to the trailing columns only). False if singular."""
    N = A.shape[0]
    for k in range(N):
        lo = min(k + kl + 1, N)
        imax = k
        vmax = abs(A[k, k])
        for i in range(k + 1, lo):
            if abs(A[i, k]) > vmax:
                vmax = abs(A[i, k])
                imax = i
        if vmax == 0.0 or not np.isfinite(vmax):
            return False
        piv[k] = imax
        ue = min(k + kl + ku + 1, N)
        if imax != k:
            for j in range(k, ue):
                tmp = A[k, j]
                A[k, j] = A[imax, j]
                A[imax, j] = tmp
        inv = 1.0 / A[k, k]
        for i in range(k + 1, lo):
            f = A[i, k] * inv
            A[i, k] = f
            if f != 0.0:
                for j in range(k + 1, ue):
                    A[i, j] -= f * A[k, j]
    return True


@jit
def band_solve(A, kl, ku, piv, b):
    """Solve with the factors of :func:`band_lu`, in place on b."""
    N = A.shape[0]
    for k in range(N):
        p = piv[k]
        if p != k:
            tmp = b[k]
            b[k] = b[p]
            b[p] = tmp
        bk = b[k]
        if bk != 0.0:
            for i in range(k + 1, min(k + kl + 1, N)):
                b[i] -= A[i, k] * bk
    for k in range(N - 1, -1, -1):
        s = b[k]
        for j in range(k + 1, min(k + kl + ku + 1, N)):
            s -= A[k, j] * b[j]
        b[k] = s / A[k, k]


@jit
def band_solve_many(A, kl, ku, piv, B):
    """Solve with the factors of :func:`band_lu` for every column of B (N x s), in place
    (the row operations of :func:`band_solve`, applied to whole rows of B)."""
    N, s = B.shape
    for k in range(N):
        p = piv[k]
        if p != k:
            for c in range(s):
                tmp = B[k, c]
                B[k, c] = B[p, c]
                B[p, c] = tmp
        for i in range(k + 1, min(k + kl + 1, N)):
            f = A[i, k]
            if f != 0.0:
                for c in range(s):
                    B[i, c] -= f * B[k, c]
    for k in range(N - 1, -1, -1):
        for j in range(k + 1, min(k + kl + ku + 1, N)):
            f = A[k, j]
            if f != 0.0:
                for c in range(s):
                    B[k, c] -= f * B[j, c]
        d = A[k, k]
        for c in range(s):
            B[k, c] = B[k, c] / d
