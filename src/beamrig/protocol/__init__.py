"""The beamrig CAN protocol: frame table, E2E protection, codec and bus opening.

``firmware-protocol/PROTOCOL.md`` is the specification; :mod:`.frames` mirrors it as
data, :mod:`.e2e` implements the profile-2 protection, :mod:`.codec` the fast
encoders/decoders, :mod:`.drive` the drive's state machine and :mod:`.bus` the
``--bus`` string.
"""
