"""Bridges to Peter Corke's toolboxes (the ``toolboxes`` extra).

- :mod:`.camera`: a Machine Vision Toolbox ``CentralCamera`` as the toolkit's ``[sensor]`` and
  back, the camera posed above the robot, and an image line as the toolkit's ``(c1, c3)``.
- :mod:`.drivers`: any controller of the toolkit as a Robotics Toolbox driver, so that
  ``Unicycle.run()`` and ``run_animation()`` drive with it.
- :mod:`.corke`: Corke's own "drive to a pose" model (``rvc3python``), read from its file.

The toolboxes are imported inside the functions that need them: the package imports without
them. It implements no equation of its own; each function names the equations it carries over.
"""
