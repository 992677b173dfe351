"""The compiled (numba) kernels: assembly, contact, banded LU and the step loop."""
