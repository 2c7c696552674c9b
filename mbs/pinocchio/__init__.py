"""The Pinocchio closed-loop solver of the half-car: the tree (tree.py), the contact point
(contact.py), the element laws and generalised forces (elements.py, compiled in kernels.py),
assembly at imposed Z_G (assembler.py), the reduced problem Q, K (reduced.py) and its tables
(tabulated.py), joint reactions (reactions.py) and the solver's facade (solver.py).  Inside this
package ``import pinocchio`` is the library (imports are absolute)."""
