"""The jit shim and the numba cache location."""
