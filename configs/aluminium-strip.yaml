# A real lab beam: a 500 x 30 x 2 mm 6061-T6 aluminium strip clamped to a 0.5 kg linear-stage
# carriage (tip sensor at the free end x = 0, carriage at x = 1).
#   E = 68.9 GPa, G = 26 GPa, rho = 2700 kg/m^3, kappa = 5/6 (rectangle)
#   A = b t = 6e-5 m^2, I = b t^3/12 = 2e-11 m^4
#   rho_A = rho A = 0.162 kg/m, EI = E I = 1.378 N m^2, kappa_G_A = kappa G A = 1.3e6 N
# So eps = EI/(kGA L^2) = 4.24e-6 (a slender beam, far from the paper's eps = 1),
# m = eps M/(rhoA L) = 2.62e-5, time unit L^2 sqrt(rhoA/EI) = 85.7 ms, force unit kGA = 1.3 MN,
# length unit L = 0.5 m.  First clamped-base mode 6.53 Hz (Euler-Bernoulli: 6.528 Hz);
# beamrig modes configs/aluminium-strip.yaml lists the rest.
config_version: 1   # the config format (beamrig config schema; older ones are migrated)
model:
  physical:
    length: 0.5
    rho_A: 0.162
    kappa_G_A: 1.3e6
    EI: 1.378
    base_mass: 0.5
grid:
  dx: 0.025            # 41 nodes: the first 5 closed-loop modes converge (beamrig modes)
time:
  dt_s: 0.001          # the loop period: offline runs step like the rig does
  duration_s: 5.0
control:
  physical:            # from: beamrig tune configs/aluminium-strip.yaml (K = 2): the first two
    stiffness_N_per_m: 970.2   # beam modes then decay to 2 % in 3.6 s (6.5 Hz, zeta 0.026;
    damping_Ns_per_m: 39.83    # 41.5 Hz, zeta 0.004); max |U| 1.2 N from the initial shape
    force_limit_N: 20.0
observer:
  c0_tilde: 0.75
  kind: auto           # the backstepping kernel is inadmissible at this eps: auto picks modal
  enabled: true
  initial_scale: 0.0   # the loop starts with the estimate at rest
initial:
  tip_deflection_m: -0.00476  # w(0,0) of paper (44)'s shape (amplitude 0.01)
  velocity: zero
sim:
  scheme: energy       # implicit: any time step (the paper scheme would need dt <= 5e-5)
  base: controlled
rig:
  rate_hz: 1000.0      # 24 samples per period of the 41 Hz second beam mode, the highest the tuned
                       # law damps (modes 1-3 resolved by the 1 ms step, beamrig modes); classic
                       # CAN at 1 Mbit/s tops out near 1.5 kHz
  collect_window: 0.6
  sensor_timeout_cycles: 5
  slew_limit_N_per_s: 1.5e4  # |dU/dt|: 15 N per 1 kHz cycle, 3/4 of the 20 N force limit:
                             # a full step takes 2 cycles, a reversal 3
  travel_limit_m: 0.05 # 50 mm either side of W_ref (rig.reference: at_enable, the default)
  speed_limit_m_per_s: 0.25  # |W_t| beyond this is a stop (simulate: max |W_t| 0.035 m/s)
