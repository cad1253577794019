"""``beamrig identify LOG``: the beam's modes and model parameters from a tap test or a chirp.

:mod:`.experiment` picks the segments of a log (the free decay, the chirp) from its
``excitation`` metadata (``control --excite``, :mod:`beamrig.rig.excitation`);
:mod:`.era` finds the modes of the free decay from the tip signals; :mod:`.fit` fits ε,
the time unit and the carriage mass.  :func:`identify` runs the three.
"""

from .experiment import Identification, identify

__all__ = ["Identification", "identify"]
