# Fig. 6: the basic maneuver with the resolved-rate equations and five dead bands eta.
# A larger eta removes the oscillation but moves the probe tip where nobody asked
# (watch tip_x, ideally 0).
#
# One file, five named scenarios (dead_band_1e-5 ... dead_band_1e-1, the names of the
# five files this replaces): each is `common:` with its own fields over it (a nested
# mapping such as `controller:` is merged key by key). Run one by its name
# (`wristdrake simulate dead_band_1e-3`) or as `examples/dead_band.yaml#dead_band_1e-3`.
common:
  duration: 8.0                        # s
  initial_positions_deg: [0, 0, 0, 0, 0, 0]
  command:                             # piecewise-constant hand-frame twist
    - {start: 0.0, twist: [0.5, 0, 0, 0, 0, 0]}   # [wx, wy, wz] rad/s, [vx, vy, vz] m/s
  controller:
    method: resolved_rate              # resolved_rate | coordinated
    coordination_band_deg: 0.01        # delta5
    rate_limits: [0.5, 0.5, 0.5, 0.5, 0.5, 0.5]   # rad/s
    period: 0.03125                    # s
    limit_aware: false                 # the paper's hard stop at a joint limit (the default: true)
  integrator: ab2                      # ab2 | euler
scenarios:                             # eta of eq. 6
  dead_band_1e-5: {name: dead band eta = 1e-5 (fig. 6), controller: {dead_band: 1.0e-5}}
  dead_band_1e-4: {name: dead band eta = 1e-4 (fig. 6), controller: {dead_band: 1.0e-4}}
  dead_band_1e-3: {name: dead band eta = 1e-3 (fig. 6), controller: {dead_band: 1.0e-3}}
  dead_band_1e-2: {name: dead band eta = 1e-2 (fig. 6), controller: {dead_band: 1.0e-2}}
  dead_band_1e-1: {name: dead band eta = 1e-1 (fig. 6), controller: {dead_band: 1.0e-1}}
