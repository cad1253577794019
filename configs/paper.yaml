# The paper's simulation (Boonkumkrong et al., section 6), collocated passivity control.
# All values in the paper's nondimensional model units.
config_version: 1   # the config format (beamrig config schema; older ones are migrated)
model:
  eps: 1.0          # shear parameter ε = EI/(κGA L²)
  base_mass: 0.05   # m
grid:
  dx: 0.025         # 41 nodes
time:
  dt: 0.01          # CFL: dt <= dx*sqrt(eps)
  duration: 10.0
control:
  c0: 1.0           # spring
  c1: 1.75          # damper
  force_limit: 100.0  # |U| saturation; far above the paper's peak force
observer:
  c0_tilde: 0.75
  enabled: false
initial:
  shape_amplitude: 0.1
  velocity: zero    # zero reproduces the paper's 6.42 s; paper_wt reads (45) as w_t
sim:
  scheme: paper     # paper = (39)-(41); energy = P1 elements + implicit midpoint
  base: controlled  # controlled | free | clamped
rig:
  # The simulated beam is released from its initial shape when the plant starts, so its base
  # moves while the controller arms (3.5 mm in the 12 arming cycles of a 50 Hz loop); a beam
  # at rest on the bench does not (the default window is 5 mm).  No model.physical: 1 = 1 m.
  start_window_m: 0.05
