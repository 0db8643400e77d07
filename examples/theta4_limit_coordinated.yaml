# Figs. 8-9, coordinated: |theta4| <= 135 deg, start theta4 = -130 deg at the singularity,
# the basic command. The coordinated movement turns joint 4 positive (to -40 deg) and
# joint 6 negative (to -90 deg), then joint 5 tilts the hand 95 deg about X6.
name: theta4-limit maneuver, coordinated
duration: 8.0                        # s
initial_positions_deg: [0, 0, 0, -130, 0, 0]
command:                             # piecewise-constant hand-frame twist
  - {start: 0.0, twist: [0.5, 0, 0, 0, 0, 0]}   # [wx, wy, wz] rad/s, [vx, vy, vz] m/s
controller:
  method: coordinated                # resolved_rate | coordinated
  dead_band: 1.0e-5                  # eta
  coordination_band_deg: 0.01        # delta5
  rate_limits: [0.5, 0.5, 0.5, 0.5, 0.5, 0.5]   # rad/s
  period: 0.03125                    # s
  limit_aware: false                 # the paper's hard stop at a joint limit (the default: true)
integrator: ab2                      # ab2 | euler
position_limits_deg:                 # overrides the model's, per joint [lower, upper]
  4: [-135, 135]
