"""The numerical analysis (the ``analysis`` extra): every model here is generated from the symbolic core.

- :mod:`.scenario`: validated scenario files (the paper's parameters live in ``scenarios/paper.toml``).
- :mod:`.status`: the one enumeration of run statuses.
- :mod:`.closed_loop`: the closed loop as numeric functions, lambdified once from sympy.
- :mod:`.casadi_model`: the same loop as CasADi functions.
- :mod:`.linearization`: the loop linearised at ``c = 0`` (python-control).
- :mod:`.simulation`: CVODES in the image and on the floor.
- :mod:`.metrics`: overshoot, settling and peaks for regulation to zero.
- :mod:`.rodas`, :mod:`.batch`: the RODAS4 building blocks and the batch simulator.
- :mod:`.sweep`: gain sweeps, linear and nonlinear.
"""
