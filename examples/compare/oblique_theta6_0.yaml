# Oblique rotation at the exact wrist singularity (theta5 = 0), theta6 = 0: a 0.5 rad/s
# rotation 30 deg from X6 toward Y6, i.e. 30 deg from the lost axis X6 and 60 deg from joint 5's
# axis Y6. Arm bent (theta2 = 30, theta3 = 60 deg) so only the wrist is singular. 2 s of command.
name: oblique rotation at theta5 = 0, theta6 = 0
duration: 8.0                        # s
initial_positions_deg: [0, 30, 60, 0, 0, 0]
command:                             # piecewise-constant hand-frame twist
  - {start: 0.0, twist: [0.4330127, 0.25, 0, 0, 0, 0]}   # [wx, wy, wz] rad/s, [vx, vy, vz] m/s
controller:
  method: coordinated                # resolved_rate | coordinated
  dead_band: 1.0e-5                  # eta
  coordination_band_deg: 0.01        # delta5
  rate_limits: [0.5, 0.5, 0.5, 0.5, 0.5, 0.5]   # rad/s
  period: 0.03125                    # s
  limit_aware: false                 # the paper's hard stop at a joint limit (the default: true)
integrator: ab2                      # ab2 | euler
