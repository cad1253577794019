"""beamrig: passivity-based boundary control of a flexible shear beam, on a CAN rig."""

__version__ = "0.1.0"
