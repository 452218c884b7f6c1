"""linetrack-analysis: symbolic and numerical analysis of image-based line tracking.

The paper analysed is "Trajectory Tracking Control for Nonholonomic Mobile
Robots by an Image-Based Approach" (``shared/paper.md``): a unicycle robot with
a downward camera drives the image of a floor line, ``c1*u + v + c3 = 0``, to
``c1 = c3 = 0`` with a Lyapunov controller (Eqs. 12-16).

Layers, each depending only on the ones before it:

- geometry: :mod:`.symbols`, :mod:`.geometry` (Eqs. 1-6, 8-9)
- kinematics: :mod:`.kinematics` (Eqs. 10-11), :mod:`.interaction` (ViSP cross-check)
- control: :mod:`.lyapunov` (Eqs. 12-16)
- analysis: :mod:`.kurashiki` (Eq. 7), :mod:`.paper` (printed forms),
  :mod:`.verification` (printed against derived)
- presentation: :mod:`.cli`, :mod:`.report`

Importing the package imports nothing heavy; import the modules you need.
"""

__version__ = "0.1.0"
