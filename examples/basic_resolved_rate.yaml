# The paper's basic test maneuver with the resolved-rate equations and the dead band
# eta = 1e-5 (figs. 4 and 5): joints 4 and 6 counter-rotate until slightly past 3 s,
# then joint 4's rate oscillates; theta4 ends near -90 deg, theta6 near +90 deg and
# joint 5 tilts the hand to 95 deg.
name: basic maneuver, resolved rate
duration: 8.0                        # s
initial_positions_deg: [0, 0, 0, 0, 0, 0]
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
