# Template for the bench rig (beamrig control --bus can0 --config configs/bench.yaml).
# Replace the model.physical block with YOUR beam and stage; the numbers below describe a
# soft-core sandwich strip (shear-flexible) and are placeholders.
#
# From a real beam to this file (README "Your beam"; configs/aluminium-strip.yaml is a
# worked example of a plain metal strip):
#   1. length = free length L [m] from the clamp to the tip sensor; rho_A = mass per metre
#      [kg/m] (rho * b * t for a b x t strip); EI = E * b t^3/12 [N m^2]; kappa_G_A =
#      kappa * G * b t [N] (kappa = 5/6 for a rectangle); base_mass = the moving carriage
#      plus what rides on it [kg].  beamrig derives eps = EI/(kGA L^2) and m from these.
#   2. beamrig modes configs/bench.yaml: check the first mode against a hand estimate
#      (Euler-Bernoulli cantilever: 0.5596 sqrt(EI/(rhoA L^4)) Hz) and see which modes the
#      grid has converged ("?") and which lie above the loop's Nyquist frequency ("*").
#   3. beamrig tune configs/bench.yaml: paste its stiffness/damping into control.physical
#      (and keep force_limit_N to what the drive can do).
#   4. beamrig simulate configs/bench.yaml, then the live run.
# With the numbers below: eps = 0.2, m = 0.667, time unit L^2 sqrt(rhoA/EI) = 96.8 ms, force
# unit kGA = 40 N, length unit L = 0.5 m.
config_version: 1   # the config format (beamrig config schema; older ones are migrated)
model:
  physical:
    length: 0.5        # L [m]
    rho_A: 0.3         # mass per length [kg/m]
    kappa_G_A: 40.0    # shear stiffness [N]
    EI: 2.0            # bending stiffness [N m^2]
    base_mass: 0.5     # moving stage mass M [kg]
grid:
  dx: 0.025            # 41 nodes: the first 5 closed-loop modes converge (beamrig modes)
time:
  dt_s: 0.001          # offline simulations only; the live loop's step is one period
  duration_s: 10.0     # offline; beamrig control runs until Ctrl-C unless --duration
control:
  physical:            # from: beamrig tune configs/bench.yaml (K = 2 modes; 2 % decay in 3.2 s)
    stiffness_N_per_m: 571.4
    damping_Ns_per_m: 28.61
    force_limit_N: 20.0  # what the drive may push; tune keeps max |U| within it
observer:
  c0_tilde: 0.75
  enabled: true
  initial_scale: 0.0   # the beam is at rest when the loop starts: start the estimate at zero
initial:
  tip_deflection_m: -0.0476  # offline simulations only: w(0,0) of paper (44)'s shape
  velocity: zero
sim:
  scheme: energy
  base: controlled
rig:
  rate_hz: 1000.0
  collect_window: 0.6   # PROTOCOL.md: stop collecting at 0.6 T
  sensor_timeout_cycles: 5
  slew_limit_N_per_s: 2.0e4  # |dU/dt|: 20 N per 1 kHz cycle, all of force_limit_N in one cycle:
                        # it slows only a reversal (-20 to +20 N takes 2 cycles), not a step
                        # (SI limits keep their meaning when EI, kGA change; left out: 1e4 N/s
                        # and 0.02 m travel apply, and control/plant refuse a hardware bus)
  travel_limit_m: 0.1   # |W - W_ref| beyond this is a TRAVEL_LIMIT stop: 0.1 m either side of W_ref
  speed_limit_m_per_s: 1.0  # |W_t| beyond this is a stop (simulate: max |W_t| 0.17 m/s)
  reference: at_enable  # W_ref = the first encoder reading while arming (absolute: encoder zero)
  reference_limit_m: 0.1 # enabling is refused when W_ref is farther than this from encoder zero
  start_window_m: 0.005 # enabling is refused when the stage moves more than this while arming,
  arming_s: 0.2         # judged over at least this long (ENABLE waits for it)
  realtime_priority: 80 # SCHED_FIFO for the loop thread (needs root or CAP_SYS_NICE)
  cpu: 1                # pin the loop to a core of its own (isolcpus=1 on the kernel line helps)
  lock_memory: true     # mlockall: no page faults in the loop
  cpu_dma_latency_us: 0 # PM QoS: no deep idle states while it runs (the default; null on a laptop)
  require_realtime: true # refuse to start unless all four above are granted (exit 2, each named)
  busy_poll: false      # true polls the bus while collecting; with SCHED_FIFO it can hit the
                        # kernel's RT throttling (sched_rt_runtime_us) unless that is lifted
