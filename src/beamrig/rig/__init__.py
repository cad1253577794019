"""The live rig: the nodes on the bus and what they share.

:mod:`.controller` (the fixed-rate loop: :mod:`.intake` takes the frames,
:mod:`.supervisor` holds the safety rules, :mod:`.sequencer` the phases, :mod:`.stage`
the position reference W_ref and the base speed,
:mod:`.recorder` the per-cycle record, :mod:`.summary` its typed result;
:mod:`.session` runs it from code: ``run_controller``) and :mod:`.plant_node` (the simulated plant,
composing a :mod:`.plant_drive` stage drive: :mod:`.native_drive` or CiA 402's)
are :class:`.node.BusNode` subclasses; :mod:`.control_step` is the observer and law of one
cycle, :mod:`.scheduler` the clock, :mod:`.phase` the loop's phases, :mod:`.events`
the rate-limited event log, :mod:`.drive_backend` the controller's drive seam (native or
CiA 402), :mod:`.excitation` the identification runs (``control --excite``), :mod:`.faults`
the plant's fault injection,
:mod:`.lifeline` ties a child plant to its parent, :mod:`.masters` one master per bus,
:mod:`.verdict` a run's ok or degraded, :mod:`.sync_clock` the lockstep run's
time (host stalls ride through), :mod:`.cycle_stats` the timing
record, :mod:`.tuning` the live gain changes (``--allow-tuning``), :mod:`.stall_recorder`
what a late thread was doing (``rig.stall_record_ms``) and :mod:`.loop_config` the config
at the loop's rate.  Each module declares
its public names in ``__all__``; nothing is imported here (the nodes pull in numba).
"""

__all__ = ["control_step", "controller", "cycle_stats", "drive_backend", "events", "excitation", "faults",
           "intake", "lifeline", "loop_config", "masters", "native_drive", "node", "phase",
           "plant_drive", "plant_node", "recorder", "scheduler", "sequencer", "session", "stage",
           "stall_recorder", "summary", "supervisor", "sync_clock", "tuning", "verdict"]
