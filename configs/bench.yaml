# Template for the bench rig (beamrig control --bus can0 --config configs/bench.yaml).
# Replace the model.physical block with YOUR beam and stage; the numbers below describe a
# soft-core sandwich strip (shear-flexible, as the shear-beam model assumes) and are
# placeholders. With them: eps = EI/(kGA L^2) = 0.2, m = eps M/(rhoA L) = 0.667,
# time unit L^2 sqrt(rhoA/EI) = 96.8 ms, force unit kGA = 40 N, length unit L = 0.5 m.
# Check the modes first:  beamrig modes configs/bench.yaml
model:
  physical:
    length: 0.5        # L [m]
    rho_A: 0.3         # mass per length [kg/m]
    kappa_G_A: 40.0    # shear stiffness [N]
    EI: 2.0            # bending stiffness [N m^2]
    base_mass: 0.5     # moving stage mass M [kg]
grid:
  dx: 0.025            # 41 nodes; at 1 kHz the step is 0.0103 model units <= dx*sqrt(eps) = 0.0112
time:
  dt: 0.01             # offline simulations only; the live loop's step is one period
  duration: 100.0      # model units (9.7 s); beamrig control runs until Ctrl-C unless --duration
control:
  c0: 1.0
  c1: 1.75
  force_limit: 0.5     # model units = 20 N at the stage
observer:
  c0_tilde: 0.75
  enabled: true
  initial_scale: 0.0   # the beam is at rest when the loop starts: start the estimate at zero
initial:
  shape_amplitude: 0.1 # offline simulations only
  velocity: zero
sim:
  scheme: energy
  base: controlled
rig:
  rate_hz: 1000.0
  collect_window: 0.6   # PROTOCOL.md: stop collecting at 0.6 T
  sensor_timeout_cycles: 5
  slew_limit: 50.0      # model force per model time: 20 N in ~40 ms
  travel_limit: 0.2     # model length = 0.1 m either side
  realtime_priority: 80 # SCHED_FIFO for the loop thread (needs root or CAP_SYS_NICE)
  cpu: 1                # pin the loop to a core of its own (isolcpus=1 on the kernel line helps)
  lock_memory: true     # mlockall: no page faults in the loop
  busy_poll: false      # true polls the bus while collecting; with SCHED_FIFO it can hit the
                        # kernel's RT throttling (sched_rt_runtime_us) unless that is lifted
