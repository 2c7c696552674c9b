"""The Pinocchio closed-loop solver of the half-car: the tree (tree.py), its generalised forces
(elements.py, compiled laws in kernels.py), the tabulated route (tabulated.py) and the solver
(solver.py).  Inside this package ``import pinocchio`` is the library (imports are absolute)."""
