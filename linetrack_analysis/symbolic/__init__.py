"""The symbolic core (sympy and numpy only): Eqs. (1)-(16) derived from the geometry and the model.

- :mod:`.symbols`: the one set of sympy symbols.
- :mod:`.geometry`: the pinhole projection of the floor line (Eqs. 1-6, 8-9).
- :mod:`.kinematics`: the unicycle (Eq. 10) and the image dynamics (Eq. 11).
- :mod:`.interaction`: the same dynamics from ViSP's line interaction matrix.
- :mod:`.lyapunov`: the Lyapunov function and the control law (Eqs. 12-16).
- :mod:`.kurashiki`, :mod:`.regions`: Kurashiki's sign formula (Eq. 7) region by region.

No module here imports casadi, numba, control, scipy or matplotlib (a test
checks this).
"""
