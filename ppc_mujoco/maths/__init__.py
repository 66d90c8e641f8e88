"""Pure mathematics: kinematics, bounds, gains, adaptation, small linear algebra, statistics.

Compiled with numba (``maths.jit``) and callable from Python, so the kernels, the tests and
the reports use one copy. Nothing here knows of MuJoCo, files or the command line.
"""
