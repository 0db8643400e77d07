# Figs. 8-9, resolved rate: the same start; the equations drive theta4 negative into its
# -135 deg limit, where it stops, and the maneuver fails.
name: theta4-limit maneuver, resolved rate
duration: 8.0                        # s
initial_positions_deg: [0, 0, 0, -130, 0, 0]
command:                             # piecewise-constant hand-frame twist
  - {start: 0.0, twist: [0.5, 0, 0, 0, 0, 0]}   # [wx, wy, wz] rad/s, [vx, vy, vz] m/s
controller:
  method: resolved_rate              # resolved_rate | coordinated
  dead_band: 1.0e-5                  # eta
  coordination_band_deg: 0.01        # delta5
  rate_limits: [0.5, 0.5, 0.5, 0.5, 0.5, 0.5]   # rad/s
  period: 0.03125                    # s
  limit_aware: false                 # the paper's hard stop at a joint limit (the default: true)
integrator: ab2                      # ab2 | euler
position_limits_deg:                 # overrides the model's, per joint [lower, upper]
  4: [-135, 135]
