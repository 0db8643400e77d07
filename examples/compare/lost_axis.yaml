# A command along the axis lost at the singularity: at theta5 = 0, theta6 = 60 deg the wrist
# cannot rotate about (cos theta6, -sin theta6, 0) = (0.5, -0.866, 0); command 0.5 rad/s about it.
# The coordinated movement must first turn joint 6 by 90 deg (3.14 s at 0.5 rad/s).
name: rotation about the lost axis at theta5 = 0, theta6 = 60 deg
duration: 8.0                        # s
initial_positions_deg: [0, 30, 60, 0, 0, 60]
command:                             # piecewise-constant hand-frame twist
  - {start: 0.0, twist: [0.25, -0.4330127, 0, 0, 0, 0]}   # [wx, wy, wz] rad/s, [vx, vy, vz] m/s
controller:
  method: coordinated                # resolved_rate | coordinated
  dead_band: 1.0e-5                  # eta
  coordination_band_deg: 0.01        # delta5
  rate_limits: [0.5, 0.5, 0.5, 0.5, 0.5, 0.5]   # rad/s
  period: 0.03125                    # s
  limit_aware: false                 # the paper's hard stop at a joint limit (the default: true)
integrator: ab2                      # ab2 | euler
