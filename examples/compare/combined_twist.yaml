# A combined twist at the wrist singularity: rotation mostly about the lost axis X6 with
# some Z6, and a linear velocity of the wrist centre (hand axes), so joints 1-3 move too.
name: combined rotation and translation at theta5 = 0
duration: 10.0                       # s
initial_positions_deg: [0, 30, 60, 0, 0, 0]
command:                             # piecewise-constant hand-frame twist
  - {start: 0.0, twist: [0.3, 0, 0.1, 0, 0.02, -0.01]}   # [wx, wy, wz] rad/s, [vx, vy, vz] m/s
controller:
  method: coordinated                # resolved_rate | coordinated
  dead_band: 1.0e-5                  # eta
  coordination_band_deg: 0.01        # delta5
  rate_limits: [0.5, 0.5, 0.5, 0.5, 0.5, 0.5]   # rad/s
  period: 0.03125                    # s
  limit_aware: false                 # the paper's hard stop at a joint limit (the default: true)
integrator: ab2                      # ab2 | euler
