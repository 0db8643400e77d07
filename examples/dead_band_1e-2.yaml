# Fig. 6: the basic maneuver with the resolved-rate equations and dead band eta = 1e-2.
# A larger eta removes the oscillation but moves the probe tip where nobody asked
# (watch tip_x, ideally 0).
name: dead band eta = 1e-2 (fig. 6)
duration: 8.0                        # s
initial_positions_deg: [0, 0, 0, 0, 0, 0]
command:                             # piecewise-constant hand-frame twist
  - {start: 0.0, twist: [0.5, 0, 0, 0, 0, 0]}   # [wx, wy, wz] rad/s, [vx, vy, vz] m/s
controller:
  method: resolved_rate              # resolved_rate | coordinated
  dead_band: 1.0e-2                  # eta
  coordination_band_deg: 0.01        # delta5
  rate_limits: [0.5, 0.5, 0.5, 0.5, 0.5, 0.5]   # rad/s
  period: 0.03125                    # s
  limit_aware: false                 # the paper's hard stop at a joint limit (the default: true)
integrator: ab2                      # ab2 | euler
