"""linetrack-analysis: symbolic and numerical analysis of image-based line tracking.

The paper analysed is "Trajectory Tracking Control for Nonholonomic Mobile
Robots by an Image-Based Approach": a unicycle robot with a downward camera
drives the image of a floor line, ``c1*u + v + c3 = 0``, to ``c1 = c3 = 0``
with a Lyapunov controller (Eqs. 12-16).

The package is layered in subpackages by dependency tier; each imports only
from the tiers above it in this list:

``symbolic`` (sympy, numpy)
    symbols, projection geometry (Eqs. 1-6, 8-9), kinematics (Eqs. 10-11),
    the ViSP interaction-matrix cross-check, the Lyapunov design (Eqs. 12-16),
    Kurashiki's sign formula (Eq. 7) and its sign regions.
``paper`` (sympy, numpy)
    the paper's printed forms and the verification registry (printed
    against derived). With ``symbolic`` this is all ``linetrack check`` needs.
``numeric`` (the ``analysis`` extra: casadi, control, scipy, numba)
    scenarios, the CasADi model, linearisation, simulation, metrics, the
    batch simulator and gain sweeps.
``robustness`` (``analysis``)
    the paper's robustness claim, one module per study.
``publish`` (``analysis`` for plots, ``notebooks`` for notebooks and PDFs)
    figures, executed notebooks, the report.

Beside them: :mod:`.defaults` (the one table of defaults), :mod:`.records`
(typed results and their strict JSON), :mod:`.files` (atomic writes) and
:mod:`.cli` (the ``linetrack`` command). The Section VII
problems get subpackages of their own beside ``robustness``. The repository's
bootstrap (``tools/environment.py``) is not part of the installed package.

Importing the package imports nothing heavy; import the modules you need.
"""

__version__ = "0.1.0"
