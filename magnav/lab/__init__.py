"""The emulated lab: the robot, its platform field and magnetometers
(:mod:`~magnav.lab.emulator`), and the lab experiment, TL calibration and closed loop
(:mod:`~magnav.lab.experiment`).

``magnav.lab`` was a module before the subpackages: its old names still resolve here for one
release, with a DeprecationWarning (:mod:`magnav._compat`).
"""

from magnav._compat import package_getattr

__getattr__ = package_getattr(__name__)
