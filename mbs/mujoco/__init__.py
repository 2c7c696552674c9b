"""The MuJoCo solver: the MJCF built with MjSpec (model), MuJoCo's own rows and passive forces
(eval), its tabulated route (tabulated, kernels), reactions, the settle mode, and the facade
(solver: :class:`mbs.mujoco.solver.MujocoSolver`).

Inside this package ``import mujoco`` is absolute and names the MuJoCo library, never this
package (Python 3 has no implicit relative imports)."""
