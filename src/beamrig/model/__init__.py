"""The beam model: discretisations, energy, modes and the offline closed loop.

Nothing is imported here (the schemes pull in numba); each module declares its
public names in ``__all__``.
"""

__all__ = ["actuator", "beam", "energy_scheme", "fem", "modes", "paper_scheme", "plant", "resolution",
           "sampled", "sensors", "simulation", "tuning"]
