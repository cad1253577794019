"""CiA 402 (CANopen) drives: a backend for ``beamrig control --drive cia402`` and a simulated drive.

The canopen library provides the CANopen services (SDO client and server, PDO mapping,
NMT, EMCY, the object dictionary from an EDS); the 402 state machine is ours
(:mod:`.state`), as non-blocking logic the loop calls once per cycle.

:mod:`.objects`  object indices, units, the identifier plan on a mixed bus
:mod:`.state`    the 402 state machine: drive side (transitions, statusword) and master side
:mod:`.pdo`      the process-data mapping and its codec (struct, no allocation beyond bytes)
:mod:`.master`   start-up configuration over SDO (PRE-OPERATIONAL → OPERATIONAL)
:mod:`.drive`    the controller's drive backend (``Cia402Drive``: the loop's seam, per cycle)
:mod:`.sim_drive` the simulated drive (canopen ``LocalNode``) behind the beam plant
:mod:`.plant`    the plant node with that drive (``beamrig plant --drive cia402``)
"""
