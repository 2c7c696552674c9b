"""Compiled (numba) kernels of the analytic solver's hot paths; the readable implementation in
analytic/kinematics.py, analytic/virtual_work.py and analytic/fast.py stays the reference and the
oracle (tests/test_kernels.py)."""
